# python -m maya_mj scene=highway duration=60 [skeleton=true] [video=out.mp4]
defaults:
  - scene: highway
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
  - _self_

duration: 60.0             # s of simulated time
seed: 0                    # one seed, one episode
ego: planner               # the basic planner drives the ego vehicle too
start_position: null       # [x, y, yaw] places the ego vehicle
# Views: the skeleton (top-down debug) view, or the 3D chase camera.
skeleton: false
video: null                # write the run to this .mp4
frame: null                # write the last frame to this .png
batchmode: false           # no window, no prompts (there is never a window: offscreen only)
nographics: false          # render nothing at all
width: 960
height: 540
pixels_per_metre: 6.0      # skeleton view scale
video_frequency: 10        # × 10 ms between video frames (10 Hz)
camera_distance: 5.0       # m behind the ego vehicle
camera_height: 1.5         # m
camera_look_at_height: 0.5 # m
# Rates, in the paper's units of 10 ms.
log_frequency: 20          # readouts: 5 Hz
control_frequency: 5       # planning and control: 20 Hz
# The paper's tire options.
traction: 0.5
forward_slip_limit: 0.1
sideway_slip_limit: 0.1
traffic:
  vehicles: null           # fleet size; null: from density
  density: 6.0             # vehicles per km of lane
  mix: {car: 0.7, suv: 0.2, truck: 0.1}
# The basic planner and its PID controllers.
planner:
  max_lateral_speed: 2.2   # m/s during a lane change
  max_lateral_accel: 1.3   # m/s²
  accepted_time_gap: 1.2   # s a lane change leaves to each new neighbour
  exit_share: 0.3          # of highway vehicles that take the exit
control:
  steer: {kp: 1.0, ki: 0.05, kd: 1.0}   # on the cross-track error at the preview point
  speed: {kp: 0.35, ki: 0.08, kd: 0.0}  # on the speed error, to throttle or brake
  preview_time: 0.5        # s ahead where the cross-track error is measured
progress: true

hydra:
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
