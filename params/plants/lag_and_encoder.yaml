# Both must-show plants of docs/plants.md at once: a 5 ms actuator lag on every joint and a
# 17-bit encoder (2^17 counts per revolution). E.g.
#   smcspo scenario IV --noise off --params params/plants/lag_and_encoder.yaml
sim:
  actuator:
    time_constant_s: 0.005
  encoder:
    counts_per_turn: 131072
