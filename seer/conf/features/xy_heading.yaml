# The same plus the car's heading relative to the road.
name: xy_heading
columns: [s, d, heading]
