# The box truck of truck.yaml, empty (7 t): the same chassis, tyres and driveline without
# its 5 t of payload, so lower, lighter and front-heavy.
name: truck_empty
# slip: our slip model (kernels on ray suspensions); mjcf: the multibody vehicle of stock
# MuJoCo (maya_mj/vehicle/multibody.py), on the test track only
model: slip
chassis:
  length: 8.5
  width: 2.5
  height: 3.4
  mass: 7000.0
  inertia: [7000.0, 42000.0, 44000.0]
  # Empty: the cab and chassis's own centre of mass, for a static stability factor of 0.85.
  com_height: 1.15
  drag_area: 5.6            # Cd 0.70 × 8 m²
  style: box_truck
geometry:
  wheelbase: 5.0
  front_axle: 2.1           # centre of mass to front axle; the front carries 58 % empty
  track_front: 2.05
  track_rear: 1.85
wheels:
  radius: 0.5
  width: 0.3
  mass: 150.0
suspension:
  travel: 0.3
  stiffness: 200000.0
  damping: 30000.0
  bump_stop_stiffness: 2000000.0
  bump_stop_damping: 77000.0
  # Leaf springs roll stiff for their rate (the springs alone give 420 and 342 kN·m/rad),
  # with bars on both axles; roll centres near the axles' height, as leaf springs have.
  roll_stiffness_front: 250000.0
  roll_stiffness_rear: 400000.0
  roll_centre_front: 0.55
  roll_centre_rear: 0.6
tire:
  # The Magic Formula (see car.yaml) for 295/80 R22.5 truck tyres, one standing in for each
  # axle end: less friction than a car's (0.75-0.85: Pacejka ch. 4's truck tyre), a
  # cornering coefficient of about 9 per rad at the rated load, and a stronger fall of
  # friction with load.
  model: magic_formula
  front:
    nominal_load: 28253.0
    p_cx1: 1.65
    p_dx1: 0.85
    p_dx2: -0.08
    p_ex1: 0.4
    p_kx1: 15.0
    p_cy1: 1.35
    p_dy1: 0.8
    p_dy2: -0.15
    p_ey1: -0.5
    p_ky1: 11.0
    p_ky2: 1.8
    r_bx1: 13.0
    r_bx2: 10.0
    r_by1: 7.0
    r_by2: 9.0
    trail: 0.06
    trail_slip: 0.12
  rear:
    nominal_load: 30607.0
    p_cx1: 1.65
    p_dx1: 0.85
    p_dx2: -0.08
    p_ex1: 0.4
    p_kx1: 15.0
    p_cy1: 1.35
    p_dy1: 0.8
    p_dy2: -0.15
    p_ey1: -0.5
    p_ky1: 11.0
    p_ky2: 1.8
    r_bx1: 13.0
    r_bx2: 10.0
    r_by1: 7.0
    r_by2: 9.0
    trail: 0.06
    trail_slip: 0.12
  # model: unity: the paper's curves.
  forward: {extremum_slip: 0.12, extremum_value: 0.85, asymptote_slip: 0.6, asymptote_value: 0.65}
  sideways: {extremum_slip: 0.16, extremum_value: 0.75, asymptote_slip: 0.5, asymptote_value: 0.6}
  relaxation_length: 0.5
  deflection_damping: 0.25
  rolling_resistance: 0.007
  load_sensitivity: 0.1     # (unity)
powertrain:
  peak_torque: 1200.0       # 7-litre turbo-diesel
  torque_curve: [[600, 0.6], [1000, 0.9], [1200, 1.0], [1800, 1.0], [2200, 0.85], [2500, 0.7]]
  idle_rpm: 600.0
  redline_rpm: 2500.0
  launch_rpm: 1200.0
  gear_ratios: [6.0, 3.6, 2.3, 1.6, 1.2, 1.0]
  reverse_ratio: 5.5
  final_drive: 3.4
  efficiency: 0.88
  upshift_rpm: [1300.0, 2200.0]
  downshift_rpm: [650.0, 1100.0]
  shift_time: 0.5
  drive_split: 0.0
  engine_brake_torque: 350.0
  max_speed: 30.6           # 110 km/h governor
brakes:
  brake_torque: 9000.0
  rear_brake_ratio: 0.8
  handbrake_torque: 20000.0
steering:
  max_angle: 0.6
  max_rate: 0.8
  ratio: 20.0
  compliance: 3.0e-5        # a truck's steering: stiffer, but under far larger moments
  caster_trail: 0.05
  lag: 0.03                 # s, the road wheels behind the steering
