# Every kinematic collider, published each step on colliders/state.
std_msgs/Header header
ColliderState[] colliders
