# The paper's table "Bicopter dynamic model parameters" (tab:parameterBicopter) verbatim; every
# figure the table does not give comes from the default profile. These inertias are ~100x below
# what a 0.725 kg frame with 0.225 m arms has (docs/simulator.md); the ground contact is softened
# so that its stiff modes stay stable with them at the default physics step.
base: default
mass: 0.725
inertia: [0.116e-3, 0.0408e-3, 0.105e-3]
arm_length: 0.225
rotor_height: 0.042
thrust_coefficient: 0.1222
gravity: 9.81
ground_stiffness: 500.0
ground_damping: 3.0
