# One ice body (a connected component of ice moving as a rigid body). SI units, world frame.
int32 id                           # stable while the body shrinks; never reused within a run
geometry_msgs/Pose pose            # position: centre of mass [m]; orientation: body frame
geometry_msgs/Twist twist          # linear [m/s] of the centre of mass, angular [rad/s]
float64 mass_kg
uint32 particle_count
bool pinned                        # held in place (it still melts and splits)
