"""What the tasks build on and that knows no task: sea, wind, rotations, the airframe, files."""
