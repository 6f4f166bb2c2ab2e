# A radiant heat source (paper Sec. 4): a disc or rectangle emitting from its local +z face.
# As a command on heat_sources/<name>/command it sets every field at once; a new name adds a source.
string name
geometry_msgs/Pose pose            # world frame [m]
string shape                       # "disc" or "rectangle"
float64 radius_m                   # disc radius
float64[2] size_m                  # rectangle extents along local x, y
float64 temperature_k
float64 emissivity                 # (0, 1]
uint32 photons_per_step
bool enabled
