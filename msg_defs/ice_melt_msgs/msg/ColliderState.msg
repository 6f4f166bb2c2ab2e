# One kinematic collider (a gripper finger, a tool): where it is and what the scene does to it.
# SI units. Pose, twist and wrench in the header's frame (the simulation frame).
string name
geometry_msgs/Pose pose
geometry_msgs/Twist twist                 # mean over the last step, as its particles move
geometry_msgs/Wrench wrench               # by ice, ice bodies and water on it, mean over the last step;
                                          # world axes, torque about the collider frame origin [N, N m]
uint32 n_contacts                         # ice-particle contacts in the last substep
bool insulated                            # true: exchanges no heat
float64 temperature_k                     # held temperature (NaN when insulated)
float64 heat_flow_w                       # heat it gave the scene over the last step (< 0: it took heat)
float64 heat_j                            # cumulative heat given since the start
uint32 commands_accepted
uint32 commands_refused
