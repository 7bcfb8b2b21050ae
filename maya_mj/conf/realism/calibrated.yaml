# The realistic variant's ranges (maya_mj.generation.realism.Realism, which holds the same
# defaults; tests/test_realism.py keeps them in step). Each [low, high] is a uniform draw,
# per episode unless said otherwise. Calibrated on ../shared/realdata only, measured with
#   python -m maya_mj.dataset import-commonroad <archive> out=...
#   python -m maya_mj.realdata.calibration real=MONA,NGSIM sim=...   (docs/calibration/)
# "MONA" is the mona-west-merge archive (drone, 5 Hz), "NGSIM" lankershim-peachtree
# (roadside video, 10 Hz imported at 5 Hz); figures are p10 / median / p90.

# Lanes of 3.5-3.75 m, as on motorways and arterials.
lane_width: [3.5, 3.75]
# Free flow: traffic.density times this.
density_factor: [0.7, 2.0]
# Congested highway episodes: this share of them holds 25-55 vehicles a km-lane (a stream
# of draws of its own: the other episodes are drawn as before; the town is never). Free
# flow alone (4-12 a km-lane) kept the main road at 28 m/s at the median, and below 16 m/s
# its lane changes were merges, 941 to the left against 8 to the right, so that a model of
# it took a slow drift to the left for a change (137 false alarms an hour on NGSIM, whose
# arterials move at 0.1 / 7.1 / 13.2 m/s). At 50-55 a km-lane the main road moves at 7 /
# 11 / 18 m/s (p10 / median / p90, 2026-12-25), in synchronized flow and stop-and-go.
# Its first vehicles start at places 700 m / density apart, as fast as their queue lets
# them flow.
congested_share: 0.3
congested_density: [25.0, 55.0]
# Below this speed (m/s, 60 km/h) highway drivers overtake on either side, as congested
# traffic may (StVO §7(2)): MOBIL without the bias to the right; in town, where drivers
# choose their lane freely (§7(3)), at every speed. With the bias at every speed, 106 of
# the congested highway's 127 slow changes went right.
keep_right_speed: 16.7
# Desired speed over the limit, and the time headway of aggressive to calm drivers (IDM's
# T). Measured as traffic engineering does, front to front over the follower's speed, of
# vehicles moving at over 5 m/s with one ahead in their lane within 80 m: MONA 0.98 / 1.77 /
# 3.45 s, NGSIM 1.37 / 2.09 / 3.72 s. T of 1.0-2.5 s gave the realistic highway 2.00 / 2.66
# / 3.78 s; these gave 1.50 / 2.14 / 3.23 s by plain IDM (the town 2.08 / 3.45 / 6.68 s; the
# same run with realism.car_following=idm), and give 1.32 / 1.93 / 3.14 s by the IIDM below
# (the town 1.78 / 2.96 / 6.19 s: its platoons open up as they leave the signals, still
# looser than the recordings').
speed_factor: [0.8, 1.15]
time_headway: [0.6, 1.8]
# Car following by the improved IDM (Treiber and Kesting 2013, 11.3.7), not plain IDM:
# IDM's followers hang back behind a leader near their own desired speed (its equilibrium
# gap grows as s* / sqrt(1 - (v/v0)^4)): with plain IDM the town's followers at v/v0 over
# 0.95, a third of them, held a median headway of 5.8 s, and doubling the traffic moved the
# town's median only from 3.91 to 3.55 s. The IIDM holds s* up to the desired speed.
# (Realistic A and C at scale 0.05 with whole tracks, 2026-12-25.)
car_following: iidm
# Lane-change duration of aggressive to calm drivers, varied by +-jitter per manoeuvre. Peak
# lateral speed of real lane changes: MONA 0.51 / 0.68 / 1.07 m/s, NGSIM 0.77 / 1.23 / 1.78
# m/s; the quintic's peak is 1.875 w / T, so T of 4-11 s on 3.6 m lanes gives 0.61-1.7 m/s
# (the realistic highway, 2026-12-25: 0.79 / 1.02 / 1.27). Duration of the lateral motion
# (0.25 m/s onset): MONA 3.8 / 5.0 / 7.6 s, NGSIM 1.6 / 2.8 / 4.4 s (its narrower town
# lanes); the realistic highway 4.0 / 4.9 / 6.2 s (2026-12-25). Only lane changes whole
# inside a track count: 131 of MONA's 351 (its tracks are short), which favours the quicker
# ones. The plain presets' quintic: 5.55 s.
lane_change_duration: [4.0, 11.0]
# In town lane changes come quick and slow: NGSIM's motion lasts 1.96 / 3.0 / 4.4 s, but
# MONA's West arterial, a town road too, takes 3.8 / 5.2 / 8.0 s (both with the labels'
# hysteresis). The planner's 1.3 m/s² of lateral acceleration kept a 3.6 m change to about
# 4 s or more, so in town the cap is 2 m/s² (a 3.6 m change in 3.2 s or more), as drivers'
# quick urban changes reach. A town of only quick changes (3.0-6.5 s: motion 1.6 / 3.6 /
# 4.2 s) taught its model that a slow drift over the marking is lane keeping: it detected
# 22 % of MONA's changes in time (cautious), 51 % at all. With 3-9 s the quintic's motion
# above the 0.25 m/s onset (0.72 of its duration) spans NGSIM's quick changes and most of
# MONA's: the planner's durations run 3.9 / 5.8 / 8.2 s (2,458 changes of realistic C at
# 30 %), the motion of the few whole in the calibration tracks 3.6 / 3.8 / 4.8 s (8), and
# the town model (again at 30 %) detects 47 % of MONA's changes in time, 88 % at all (but
# NGSIM's quick ones less often in time: 13 % against 26 %; 72 % at all against 69 %).
# Trained on all of realistic C it finds 69 % of MONA's in time and 18 % of NGSIM's.
urban_lane_change_duration: [3.0, 9.0]
urban_lane_change_accel: 2.0
lane_change_jitter: 0.25
max_lane_change_time: 12.0
# Lane changes given up before the marking (the driver steers back). Not measurable in the
# recordings' labels, which need a crossing; a few per cent, as in naturalistic studies.
lane_change_abort_share: 0.04
# Per driver, the std of their drift off the lane's centre while lane keeping, an
# Ornstein-Uhlenbeck process of this time constant, matched first on the lateral speed in
# lane keeping (what a predictor must not take for a lane change), 1 s smoothed, p10 /
# median / p90: MONA 0.018 / 0.098 / 0.258 m/s, NGSIM 0.017 / 0.111 / 0.473 m/s; these
# give 0.017 / 0.11 / 0.32 m/s on the realistic highway. Std of d over 10 s of lane
# keeping: MONA 0.13 / 0.25 / 0.38 m (NGSIM's tracks are too short), these 0.10 / 0.20 /
# 0.33 m. Wider or quicker wander would put wheels on the markings or raise the lateral
# speeds above the recordings'; the rest of MONA's 10 s spread is likely its lanelets'
# centre lines, which are not the lanes' exact centres over 150 m. Checked on the distance
# from the lane's centre in lane keeping (|lane_offset|): MONA 0.07 / 0.35 / 0.85 m, NGSIM
# 0.05 / 0.28 / 0.85 m; the realistic highway 0.04 / 0.25 / 0.61 m, the town 0.05 / 0.27 /
# 0.63 m. The drift is held inside the markings (planner.wander_margin: the car's side 0.1 m
# inside), which caps |lane_offset| near 0.7 m: unbounded, the same drivers reached 0.81 m
# at p90 but put cars into the oncoming lane at junctions, 20 crashes in four town
# episodes. A real p90 of 0.85 m has cars over the marking, or lanelet centres off the
# lanes' by tenths of a metre.
# Since 2026-12-25 the steering's derivative leaves the drift out (it had thrown the wheel
# from lock to lock at town speeds, which added lateral motion): the drivers of [0.25,
# 0.75] then gave the realistic highway 0.013 / 0.072 / 0.198 m/s of lateral speed in lane
# keeping and a 10 s spread of 0.07 / 0.14 / 0.26 m, under MONA's (measured again: 0.017 /
# 0.092 / 0.230 m/s, 0.12 / 0.24 / 0.37 m; docs/calibration/), and a model of them raised
# more false alarms on the recordings (54 against 45 on NGSIM). 1.4 times the spread gives
# 0.013 / 0.091 / 0.254 m/s and 0.09 / 0.18 / 0.32 m (scale 0.05, whole tracks).
lateral_wander: [0.35, 1.05]
wander_time: 10.0
# The line each driver holds (normal per driver, about the lane's centre; the drift wanders
# about it, and the markings still bound it). Measured with map_offset below as the mean
# lane_offset of 5 s of lane keeping (calibration's lane_keep_position), p10 / median /
# p90 and its std: MONA -0.66 / -0.16 / 0.37 m, std 0.40 m (NGSIM has only 12 such
# stretches); the realistic highway with every driver on the centre and an exact map gave
# -0.40 / 0.01 / 0.39 m, std 0.32 m, and |lane_offset| 0.22 / 0.58 m (median / p90)
# against MONA's 0.35 / 0.81. The missing spread is split between drivers' own sides of
# the lane (naturalistic studies give some 0.2 m between drivers) and the map below. With
# both, the realistic highway holds -0.51 / 0.02 / 0.53 m, std 0.41 m, |lane_offset| 0.31 /
# 0.72 m; the town -0.66 / -0.09 / 0.52 m, std 0.43 m, |lane_offset| 0.32 / 0.77 m.
lane_position: 0.2
# The tracker, on the recorded features only (not the physics), per track (log-uniform):
# jitter of d about its 1 s average in lane keeping: MONA 0.006 / 0.009 / 0.016 m, NGSIM
# 0.003 / 0.021 / 0.064 m (this includes the drivers' own small corrections); the realistic
# highway 0.012 / 0.024 / 0.047 m (2026-12-25), between the drone and the video tracker.
position_jitter: [0.004, 0.06]
heading_jitter: [0.001, 0.01]
# Per episode, the recorded heading is off the direction of motion by a bias in +-this:
# MONA's is 0.034 rad for every vehicle (p10-p90 0.033-0.035), NGSIM's 0.000.
heading_bias: 0.04
# Per episode and lane, the map's centre line off the painted lane's centre, uniform in
# +-this (std 0.26 m), on lane_offset only: what a tracker measures against. Lanelets drawn
# by hand on aerial images, as the recordings' are, are off by tenths of a metre: MONA's
# vehicles hold a line 0.16 m right of its lanelets' centres at the median, NGSIM's
# tracks 0.16 m left of them on average (mean lane_offset per lane-keeping track). With
# +-0.35 m the realistic highway's held line was -0.47 / 0.02 / 0.48 m, std 0.38 m, its
# |lane_offset| 0.29 / 0.68 m (median / p90); +-0.45 m covers the rest of MONA's spread.
map_offset: 0.45
# The town as an arterial grid. The recordings are arterials between signals: MONA's West
# arterial and Merge sites move at 12.8 / 15.9 / 18.9 m/s (lane changes at 12.4 / 15.2 /
# 18.0), NGSIM's Lankershim and Peachtree, with their signals, at 0.1 / 7.1 / 13.2 m/s (lane
# changes at 5.3 / 7.9 / 13.2). The 160 m blocks of one 22 s green that the urban scene had
# kept a third of the town's traffic standing, at 0.0 / 4.0 / 10.2 m/s, and its lane changes
# at 5.1 / 7.6 / 10.4 m/s. Arterial signals stand 150-400 m apart, with greens of 20-45 s,
# and are often coordinated; the speed limit is one of 40-70 km/h. With these (and drivers
# going straight free to overtake) the town moves at 0.0 / 5.3 / 13.4 m/s (2026-12-25) and
# changes lanes at 7.2 / 10.0 / 14.0 m/s: a town of signals at every block still stands more
# than the recordings' roads between them.
urban_block_length: [160.0, 400.0]
urban_approach_length: [120.0, 400.0]
urban_green: [20.0, 45.0]
urban_coordination: 0.5
