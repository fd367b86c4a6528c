# Written for curveplan's tests (not from a public repository): a ROS map_server description of the real
# image intel-lab.png (bench-mr's image maze, see README.md). The resolution and origin are made up (one pixel
# = 0.1 m, the lower-left corner at the origin); the thresholds are map_server's defaults.
image: intel-lab.png
resolution: 0.1
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
