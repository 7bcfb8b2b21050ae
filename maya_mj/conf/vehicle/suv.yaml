# Sport utility vehicle: heavier, taller and with all-wheel drive; a little slower than
# the car and with a lower lateral limit (higher centre of mass, all-season tires).
name: suv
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
tire:
  forward: {extremum_slip: 0.12, extremum_value: 0.95, asymptote_slip: 0.6, asymptote_value: 0.72}
  sideways: {extremum_slip: 0.15, extremum_value: 0.85, asymptote_slip: 0.5, asymptote_value: 0.68}
  relaxation_length: 0.33
  deflection_damping: 0.25
  rolling_resistance: 0.014
  load_sensitivity: 0.12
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
