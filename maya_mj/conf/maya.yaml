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
predict: null              # an exported seer model (seer.export): its intents, paths and risk zones live
predict_device: cpu        # cpu or cuda
frame: null                # write the last frame to this .png
# The paper's batch mode for data collection (-batchmode): no window (there never is one,
# drawing is offscreen) and no wall-clock pacing (realtime=true beside it is refused); the
# dumps, streams, video and frame= stay as set. nographics=true (-nographics) draws nothing.
batchmode: false
nographics: false          # render nothing at all
width: 960
height: 540
pixels_per_metre: 6.0      # skeleton view scale
video_frequency: 10        # × 10 ms between video frames (10 Hz)
camera_distance: 5.0       # m behind the ego vehicle
camera_height: 1.5         # m
camera_look_at_height: 0.5 # m
# Sensors on the ego vehicle, and the paper's dumps to files (frequencies × 10 ms).
dump_png: false            # the three cameras' images, with the ground truth as JSON
dump_lidar: false          # LIDAR scans as .npz (points, distance, what each ray hit)
dump_hd_map: false         # the HD map with the traffic lights' states, as JSON
dump_png_frequency: 500
dump_lidar_frequency: 500
dump_hd_map_frequency: 5000
dump_dir: dumps
lidar_format: npz          # or npy: the points alone
no_bbox: false             # leave the vehicles' boxes off the images
no_vehicle_name: false     # leave their names off
cameras: {width: 640, height: 480}  # the ego's three cameras (the chase view is width/height)
lidar:
  rays: 10000
  channels: 25
  horizontal_fov: 360.0    # degrees
  vertical_fov: [-25.0, 5.0]
  range: 100.0             # m
# Streams out and the control port in: tcp://127.0.0.1:PORT or shm://NAME (docs/STREAMS.md).
log_port: null             # every vehicle's state at each readout (log_frequency)
log_port_lidar: null       # the ego's LIDAR scans
log_port_image: null       # the ego's camera images with the ground truth
log_port_hd_map: null      # the HD map and the lights' states
control_port: null         # the ego's controls from an outside driver
control_token: null        # a secret the control port's TCP clients must send (meta "token")
realtime: false            # pace the simulation to the wall clock (for outside drivers)
realtime_factor: 1.0       # with realtime=true: simulated seconds per wall second (4: 4x the clock)
log_lidar_frequency: 100   # × 10 ms
log_image_frequency: 100
log_hd_map_frequency: 5000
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
  speed: {kp: 1.0, ki: 0.3, kd: 0.0}    # m/s² on the error to the reference speed, added to the plan
  preview_time: 0.5        # s ahead where the cross-track error is measured
progress: true

hydra:
  help:  # --help: this header, then the groups and the composed config
    header: |
      python -m maya_mj scene=highway duration=60 [skeleton=true] [video=out.mp4]
      Options are key=value (Hydra overrides). The paper's spellings work as well:
      --key value or --key=value for a top-level option (--log_frequency 20),
      -batchmode for batchmode=true and -nographics for nographics=true.
  output_subdir: null
  run:
    dir: .
  job:
    chdir: false
