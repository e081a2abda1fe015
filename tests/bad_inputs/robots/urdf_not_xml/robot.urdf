this is not a robot
