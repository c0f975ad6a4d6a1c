"""The model, pure: equations and descriptions. The Hill muscle (`muscle`), its tendon
(`tendon`) and fibre types (`fibres`), the activation, the joint's geometry (`joint`), the
energy models (`energy`), the stimulation (`emg`), the robot's body (`morphology`), the
water (`water`), the joint wave (`wave`), the target kinematics (`target`) and the muscle
parameters (`parameters`). Scalar kernels that numba compiles and frozen dataclasses;
imports only `salamuscle.base` and `salamuscle.reference`. docs/model.md explains each."""
