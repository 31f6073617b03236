# Actuator dynamics (docs/plants.md): a first-order lag of 5 ms between the command and the
# torque on every joint, the issue's must-show. On top of any preset with --params, e.g.
#   smcspo scenario IV --noise off --params params/plants/actuator_lag_5ms.yaml
# With the controller's default design (lambda_d = 120 rad/s) 5 ms is just inside the closed
# loop's margin: at 6 ms the arms go into a limit cycle, from 7 ms they diverge (docs/plants.md).
sim:
  actuator:
    time_constant_s: 0.005   # s, every joint
