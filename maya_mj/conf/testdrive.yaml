# python -m maya_mj.vehicle.testdrive vehicle=car maneuver=accel
defaults:
  - vehicle: car
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
  - _self_

# accel, brake, skidpad, limit_step_steer, handbrake_turn, coast, park, endurance (a laden
# truck rolls over in it: rolled_over_at_s), steady_circle, step_steer, sine_with_dwell,
# double_lane_change, tip_over, or all
maneuver: accel
# The paper's tire options (Table 4).
traction: 0.5
forward_slip_limit: 0.1
sideway_slip_limit: 0.1
anti_lock_brakes: true
grade: 0.05        # for maneuver=park: rise over run

hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
