# python -m maya_mj.vehicle.testdrive vehicle=car maneuver=accel
defaults:
  - vehicle: car
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
  - _self_

# accel, brake, skidpad, step_steer, handbrake_turn, coast, park, endurance, or all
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
