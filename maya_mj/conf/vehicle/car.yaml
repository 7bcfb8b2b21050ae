# Passenger car: the paper's baseline vehicle (Xing & Xiao 2017, Table 2).
# Units: SI (m, kg, N, N·m, rad, s); engine speeds in rpm.
name: car
chassis:
  length: 4.6
  width: 1.85
  height: 1.45
  # The paper's "Mass 50 kg" is read as a wheel's (see wheels.mass); a mid-size sedan
  # with a 590 lb-ft engine weighs about 1.5 t.
  mass: 1500.0
  # Principal moments of inertia about the centre of mass (roll, pitch, yaw), kg·m².
  inertia: [550.0, 2200.0, 2450.0]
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
tire:
  # Slip-based friction curves (Unity-style): value × load = force, at extremum and
  # asymptote slips. Forward slip is the slip ratio, sideways slip is tan(slip angle).
  forward: {extremum_slip: 0.12, extremum_value: 1.0, asymptote_slip: 0.6, asymptote_value: 0.75}
  sideways: {extremum_slip: 0.14, extremum_value: 0.95, asymptote_slip: 0.5, asymptote_value: 0.75}
  relaxation_length: 0.3    # contact-patch relaxation length, m (about one radius)
  deflection_damping: 0.25  # carcass damping, N per N of load per m/s of deflection rate
  rolling_resistance: 0.012
  load_sensitivity: 0.1     # friction drops 10 % per 100 % load above nominal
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
