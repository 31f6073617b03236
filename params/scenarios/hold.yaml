# Any robot: the arms hold their initial positions (0 clamped into the URDF limits, unless
# `sim.initial_positions` says otherwise) for 5 s, no contact, no force. Names no robot: give
# one, e.g. `smcspo scenario hold --urdf ur5_robot.urdf --arms arm:tool0`, and put the forces
# of your case in a `--params` file (`sim.external`, `sim.joint_torques`, `sim.contact.pairs`
# keyed by your URDF's link and joint names; params/sim.yaml shows the form).
scenario:
  duration_s: 5.0
sim:
  # No encoder noise here: the paper's 0.08 deg noise is scaled for its arm (turn it on with
  # `--noise on`).
  noise:
    enabled: false
