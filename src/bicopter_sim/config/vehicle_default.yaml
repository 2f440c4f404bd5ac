# Physically consistent bicopter (docs/simulator.md, "Default profile"): inertia from the mass
# distribution below, thrust curve of a Sunnysky X2216 800 KV with a 10-inch propeller on 3S.
# SI units, radians; body frame FLU with origin at the CoG (positions of mass_items are taken from
# the rotor-hub plane and re-centred on the CoG they add up to).
mass_items:
  - {name: motor_left,   mass: 0.070,  pos: [0.0,  0.225, -0.015]}
  - {name: motor_right,  mass: 0.070,  pos: [0.0, -0.225, -0.015]}
  - {name: prop_left,    mass: 0.015,  pos: [0.0,  0.225,  0.0]}
  - {name: prop_right,   mass: 0.015,  pos: [0.0, -0.225,  0.0]}
  - {name: servo_holder_left,  mass: 0.0334, pos: [0.0,  0.215, -0.030]}
  - {name: servo_holder_right, mass: 0.0334, pos: [0.0, -0.215, -0.030]}
  - {name: arm_left,     mass: 0.035,  pos: [0.0,  0.120, -0.045], rod_y: 0.19}
  - {name: arm_right,    mass: 0.035,  pos: [0.0, -0.120, -0.045], rod_y: 0.19}
  - {name: esc_left,     mass: 0.025,  pos: [0.0,  0.100, -0.050]}
  - {name: esc_right,    mass: 0.025,  pos: [0.0, -0.100, -0.050]}
  - {name: battery,      mass: 0.150,  pos: [0.0,  0.0,   -0.085], box: [0.10, 0.035, 0.025]}
  - {name: body,         mass: 0.2182, pos: [0.0,  0.0,   -0.0364], box: [0.12, 0.07, 0.05]}
arm_length: 0.225
rotor_height: 0.042
thrust_coefficient: 0.1222     # C_T, T = C_T rho n^2 D^4 (the paper's value; APC-class 10x4.5)
torque_coefficient: 0.0072     # C_Q = C_P / (2 pi), C_P ~ 0.045
prop_diameter: 0.254           # 10 inch
air_density: 1.225
rotor_inertia: 6.0e-5          # propeller (15 g) + motor bell about the spin axis
rotor_time_constant: 0.05
max_rotor_speed: 727.0         # rad/s (6940 rpm): 8.34 N = 0.85 kgf per rotor at full throttle
esc_pwm_min: 1000.0
esc_pwm_max: 2000.0
spin_left: 1                   # left propeller counter-clockwise seen from above
spin_right: -1
servo_range: 0.7854            # +-45 deg: 1000..2000 us at 636.6 us/rad
servo_rate_max: 10.47          # MG90S 0.1 s / 60 deg at 4.8 V
servo_time_constant: 0.02
servo_deadband_us: 5.0
servo_center_us: 1500.0
servo_us_per_rad: 636.62       # 1000 us per 90 deg
servo_pwm_min: 1000.0
servo_pwm_max: 2000.0
servo_dir_left: 1              # mirror-mounted: PWM above centre tilts the left rotor forward
servo_dir_right: -1            # ... and the right rotor backward
drag_area: [0.010, 0.012, 0.030]
centre_of_pressure: [0.0, 0.0, 0.01]
rotor_drag_coefficient: 1.0e-4
flapping_coefficient: 2.5e-6    # fitted: 8 kn head wind holds ~5 deg nose-up with the paper's gains (docs/simulator.md)
# thrust change per (rad/s of rotor speed * m/s of gust) at a hub, from blade-element momentum
# theory for this rotor at hover in 8-10 kn (docs/simulator.md): in-plane (translational lift)
# and axial (air flowing up through the disc)
thrust_gust_edgewise: 2.6e-4
thrust_gust_axial: 5.2e-4
rig_pivot: [0.0, 0.0, 0.0]
rig_viscous: [0.002, 0.002, 0.002]
rig_coulomb: [0.001, 0.001, 0.001]
rig_limits: [0.5236, 0.5236, .inf]   # +-30 deg roll and pitch, yaw free
rig_stop_stiffness: 5.0
rig_stop_damping: 0.05
feet: [[0.06, 0.08, -0.08], [0.06, -0.08, -0.08], [-0.06, 0.08, -0.08], [-0.06, -0.08, -0.08]]
contact_points: [[0.0, 0.225, 0.06], [0.0, -0.225, 0.06], [0.06, 0.0, 0.04], [-0.06, 0.0, 0.04]]
ground_stiffness: 2000.0
ground_damping: 10.0
ground_friction: 0.6
