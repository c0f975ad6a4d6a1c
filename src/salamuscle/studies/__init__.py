"""Questions answered in reports: the timing of muscle activation against body bending
(`timing`, docs/timing.md) and the robot's chapter 5 studies (`robot`, docs/robot.md)."""
