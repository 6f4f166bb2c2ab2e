std_msgs/Header header
HeatSource[] sources
