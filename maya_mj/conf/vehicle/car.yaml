# Passenger car: the paper's baseline vehicle (Xing & Xiao 2017, Table 2).
# Units: SI (m, kg, N, N·m, rad, s); engine speeds in rpm.
name: car
# slip: our slip model (kernels on ray suspensions); mjcf: the multibody vehicle of stock
# MuJoCo (maya_mj/vehicle/multibody.py), on the test track only
model: slip
chassis:
  length: 4.6
  width: 1.85
  height: 1.45
  # The paper's "Mass 50 kg" is read as a wheel's (see wheels.mass); a mid-size sedan
  # with a 590 lb-ft engine weighs about 1.5 t.
  mass: 1500.0
  # Principal moments of inertia about the centre of mass (roll, pitch, yaw), kg·m².
  inertia: [600.0, 2500.0, 2900.0]
  com_height: 0.55          # centre of mass above the road at rest
  drag_area: 0.66           # Cd·A, m² (Cd 0.30 × 2.2 m²)
  style: sedan              # body shape for the MJCF: sedan, suv or box_truck
geometry:
  wheelbase: 2.85
  front_axle: 1.45          # centre of mass to front axle: the rear axle carries 51 %
  track_front: 1.58
  track_rear: 1.58
wheels:
  radius: 0.34
  width: 0.245
  mass: 50.0                # the paper's 50 kg: tire, rim, hub and brake of one corner
suspension:
  travel: 0.3               # paper: suspension distance 0.3 m
  stiffness: 25000.0        # paper: 25,000 N/m (per wheel)
  damping: 3500.0           # ζ ≈ 0.5 on a 375 kg corner
  bump_stop_stiffness: 250000.0
  bump_stop_damping: 10000.0  # ζ ≈ 0.5 on the bump stop: a hard landing does not bounce
  # Anti-roll bars (N·m/rad beyond the springs' 31 kN·m/rad an axle): a sports sedan's
  # front-biased split, about 60 % of the total roll stiffness at the front, for a roll
  # gradient near 4 deg/g (Milliken & Milliken, Race Car Vehicle Dynamics, ch. 18; road
  # sedans 3-5 deg/g, Gillespie, Fundamentals of Vehicle Dynamics, ch. 8).
  roll_stiffness_front: 40000.0
  roll_stiffness_rear: 16000.0
  roll_centre_front: 0.07   # MacPherson strut front, multi-link rear (Gillespie ch. 7)
  roll_centre_rear: 0.11
tire:
  # Pacejka's Magic Formula per axle (dynamics.py; the coefficients' meanings in
  # params.MagicFormula), for a 225/50 R17 touring tyre. The shape and curvature factors are
  # those of the ADAMS handbook's passenger tyre that CommonRoad's vehicle models ship
  # (p_cx1 1.64, p_ex1 0.46, p_cy1 1.35), the friction set for 36-42 m from 100 km/h and
  # 0.85-0.95 g on the skidpad (Car and Driver's test figures for mid-size sedans), with
  # friction falling 10-12 % per 100 % of extra load (Pacejka, Tire and Vehicle Dynamics,
  # 3rd ed., ch. 4: p_dy2 -0.05 to -0.15), and a cornering stiffness that peaks at
  # 19.2 Fz0/rad (about 16 times the load at Fz0: 15-25, Pacejka ch. 1), for a peak slip
  # angle near 9°. Front and rear are the same tyre; the understeer comes from the
  # steering's compliance (steering:), the roll-stiffness split and the load sensitivity.
  # The stiffer 24 Fz0/rad of a summer tyre answered ISO 7401's step in 0.18 s, quicker
  # than the 0.2-0.3 s of published mid-size cars (docs/VEHICLES.md).
  model: magic_formula
  front:
    nominal_load: 3614.0    # N: the static load of a front wheel
    p_cx1: 1.65
    p_dx1: 1.05
    p_dx2: -0.08
    p_ex1: 0.4
    p_kx1: 20.0
    p_cy1: 1.35
    p_dy1: 1.02
    p_dy2: -0.12
    p_ey1: -0.5
    p_ky1: 19.2
    p_ky2: 1.8
    r_bx1: 13.0
    r_bx2: 10.0
    r_by1: 7.0
    r_by2: 9.0
    trail: 0.035            # m: a passenger tyre's pneumatic trail, about a sixth of the patch
    trail_slip: 0.12
  rear:
    nominal_load: 3744.0
    p_cx1: 1.65
    p_dx1: 1.05
    p_dx2: -0.08
    p_ex1: 0.4
    p_kx1: 20.0
    p_cy1: 1.35
    p_dy1: 1.02
    p_dy2: -0.12
    p_ey1: -0.5
    p_ky1: 19.2
    p_ky2: 1.8
    r_bx1: 13.0
    r_bx2: 10.0
    r_by1: 7.0
    r_by2: 9.0
    trail: 0.035
    trail_slip: 0.12
  # model: unity takes the paper's slip-based friction curves (Unity-style): value × load =
  # force, at extremum and asymptote slips. Forward slip is the slip ratio, sideways slip is
  # tan(slip angle).
  forward: {extremum_slip: 0.12, extremum_value: 1.0, asymptote_slip: 0.6, asymptote_value: 0.75}
  sideways: {extremum_slip: 0.14, extremum_value: 0.95, asymptote_slip: 0.5, asymptote_value: 0.75}
  relaxation_length: 0.5    # contact-patch relaxation length, m (Pacejka ch. 7: 0.4-0.8 m)
  deflection_damping: 0.25  # carcass damping, N per N of load per m/s of deflection rate
  rolling_resistance: 0.012
  load_sensitivity: 0.1     # (unity) friction drops 10 % per 100 % load above nominal
powertrain:
  peak_torque: 800.0        # paper: 590 lb-ft
  # Torque curve as (rpm, fraction of peak), linear in between.
  torque_curve: [[800, 0.55], [1500, 0.75], [2500, 0.95], [3500, 1.0], [5000, 1.0], [6000, 0.85], [6500, 0.75]]
  idle_rpm: 800.0
  redline_rpm: 6500.0
  launch_rpm: 2500.0        # torque-converter stall speed at full throttle
  gear_ratios: [3.6, 2.19, 1.41, 1.0, 0.83, 0.69]   # paper: 6 gears
  reverse_ratio: 3.2
  final_drive: 3.15
  efficiency: 0.9
  upshift_rpm: [2200.0, 6000.0]    # at zero and full throttle
  downshift_rpm: [1100.0, 3000.0]  # at zero and full throttle; gap > ratio step: hysteresis
  shift_time: 0.25
  drive_split: 0.0          # share of drive torque to the front axle: rear-wheel drive
  engine_brake_torque: 60.0 # engine drag at redline with the throttle closed
  max_speed: 69.4           # electronic limiter, 250 km/h
brakes:
  brake_torque: 2000.0      # paper: 1475 lb-ft × input, per wheel
  rear_brake_ratio: 0.6     # rear wheels get 60 % (front bias keeps the rear stable)
  handbrake_torque: 6000.0  # paper: 4425 lb-ft × input, rear wheels
steering:
  max_angle: 0.61           # 35° at the road wheels
  max_rate: 1.2             # rad/s at the road wheels
  ratio: 15.5               # steering wheel to road wheels
  # The steering's give: 1/6000 rad per N·m about the kingpin (a column and rack of about
  # 6 kN·m/rad at the road wheel), with 25 mm of caster trail. Compliance steer gives a
  # road car 1-3 deg/g of its understeer (Gillespie ch. 6; Milliken ch. 5).
  compliance: 1.67e-4
  caster_trail: 0.025
  lag: 0.03                 # s, the road wheels behind the steering
