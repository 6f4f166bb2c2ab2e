std_msgs/Header header             # stamp: simulation time; frame_id: the world frame
IceBody[] bodies
