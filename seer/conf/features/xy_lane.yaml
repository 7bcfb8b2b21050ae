# s and d, plus where in its lane the car is: the offset from the centre line of the lane
# its centre is in (m, positive to the left). A map and a tracked position give it, in the
# simulator and in real recordings alike; it shows how near the marking a drift has come.
name: xy_lane
columns: [s, d, lane_offset]
