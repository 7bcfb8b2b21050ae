# Sport utility vehicle: heavier, taller and with all-wheel drive; a little slower than
# the car and with a lower lateral limit (higher centre of mass, all-season tires).
name: suv
# slip: our slip model (kernels on ray suspensions); mjcf: the multibody vehicle of stock
# MuJoCo (maya_mj/vehicle/multibody.py), on the test track only
model: slip
chassis:
  length: 4.9
  width: 1.95
  height: 1.8
  mass: 2200.0
  inertia: [900.0, 3600.0, 3900.0]
  com_height: 0.75
  drag_area: 1.05           # Cd 0.36 × 2.9 m²
  style: suv
geometry:
  wheelbase: 2.95
  front_axle: 1.4
  track_front: 1.65
  track_rear: 1.65
wheels:
  radius: 0.38
  width: 0.255
  mass: 55.0
suspension:
  travel: 0.3
  stiffness: 36000.0        # keeps the static sag near half the 0.3 m travel
  damping: 5000.0
  bump_stop_stiffness: 360000.0
  bump_stop_damping: 14000.0
  # Anti-roll bars beyond the springs' 49 kN·m/rad an axle, front-biased as on the car,
  # for a roll gradient near 5 deg/g (SUVs 4-6 deg/g: Gillespie ch. 8).
  roll_stiffness_front: 50000.0
  roll_stiffness_rear: 20000.0
  roll_centre_front: 0.09
  roll_centre_rear: 0.13
tire:
  # The Magic Formula (see car.yaml) for a 255/55 R19 all-season tyre: less friction than
  # the car's touring tyre (36-45 m from 100 km/h and 0.75-0.85 g for mid-size SUVs, Car
  # and Driver's test figures) and a softer carcass. The rest as on the car.
  model: magic_formula
  front:
    nominal_load: 5668.0
    p_cx1: 1.65
    p_dx1: 0.98
    p_dx2: -0.08
    p_ex1: 0.4
    p_kx1: 20.0
    p_cy1: 1.35
    p_dy1: 0.93
    p_dy2: -0.12
    p_ey1: -0.5
    p_ky1: 21.0
    p_ky2: 1.8
    r_bx1: 13.0
    r_bx2: 10.0
    r_by1: 7.0
    r_by2: 9.0
    trail: 0.04
    trail_slip: 0.12
  rear:
    nominal_load: 5123.0
    p_cx1: 1.65
    p_dx1: 0.98
    p_dx2: -0.08
    p_ex1: 0.4
    p_kx1: 20.0
    p_cy1: 1.35
    p_dy1: 0.93
    p_dy2: -0.12
    p_ey1: -0.5
    p_ky1: 21.0
    p_ky2: 1.8
    r_bx1: 13.0
    r_bx2: 10.0
    r_by1: 7.0
    r_by2: 9.0
    trail: 0.04
    trail_slip: 0.12
  # model: unity: the paper's curves.
  forward: {extremum_slip: 0.12, extremum_value: 0.95, asymptote_slip: 0.6, asymptote_value: 0.72}
  sideways: {extremum_slip: 0.15, extremum_value: 0.85, asymptote_slip: 0.5, asymptote_value: 0.68}
  relaxation_length: 0.55
  deflection_damping: 0.25
  rolling_resistance: 0.014
  load_sensitivity: 0.12    # (unity)
powertrain:
  peak_torque: 500.0       # 3.5-litre V6; the paper's 800 N·m is the car's
  torque_curve: [[750, 0.6], [1500, 0.85], [2000, 1.0], [4500, 1.0], [5500, 0.85], [6000, 0.75]]
  idle_rpm: 750.0
  redline_rpm: 6000.0
  launch_rpm: 2300.0
  gear_ratios: [4.17, 2.34, 1.52, 1.14, 0.87, 0.69]
  reverse_ratio: 3.4
  final_drive: 3.27
  efficiency: 0.88
  upshift_rpm: [1500.0, 5600.0]
  downshift_rpm: [700.0, 2700.0]
  shift_time: 0.3
  drive_split: 0.4          # all-wheel drive, 40 % front
  engine_brake_torque: 70.0
  max_speed: 58.3           # 210 km/h
brakes:
  brake_torque: 2800.0
  rear_brake_ratio: 0.6
  handbrake_torque: 6000.0
steering:
  max_angle: 0.61
  max_rate: 1.1
  ratio: 16.0
  compliance: 1.5e-4
  caster_trail: 0.03
  lag: 0.03                 # s, the road wheels behind the steering
