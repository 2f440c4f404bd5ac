"""rosbag2 bags: writing, reading, info, repair; the recorder and replay nodes."""
