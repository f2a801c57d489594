# pr2_controllers_msgs/Pr2GripperCommand: the gap between the fingers (m) and the largest effort (N; negative: no limit)
float64 position
float64 max_effort
