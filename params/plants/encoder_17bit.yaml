# Encoder quantization (docs/plants.md): 2^17 = 131072 counts per joint revolution (a 17-bit
# encoder on the joint: a step of 4.79e-5 rad), the issue's must-show. On top of any preset
# with --params, e.g.
#   smcspo scenario IV --noise off --params params/plants/encoder_17bit.yaml
# (--noise off switches off the paper's held noise only; the quantization stays.)
sim:
  encoder:
    counts_per_turn: 131072
