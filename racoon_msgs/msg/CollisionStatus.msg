# Distances between the servicer's links, its bus and the target (coal), at the control rate.
# Pairs: arm self-collision, servicer bus vs arm, target bus and panels vs arm and servicer bus.

std_msgs/Header header                # stamp: simulated time [s]; frame_id: "world"
string[] name_a                       # first shape of each pair, e.g. "link_4"
string[] name_b                       # second shape of each pair, e.g. "target_panel_left"
float64[] distance                    # signed distance per pair [m]; negative: penetration depth
geometry_msgs/Point[] point_a         # nearest point on name_a, in "world" [m]
geometry_msgs/Point[] point_b         # nearest point on name_b, in "world" [m]
float64 min_distance                  # smallest distance over all pairs [m]
string min_pair                       # "name_a/name_b" of the smallest distance
bool contact                          # true when any distance is at or below the contact margin
string[] contacts                     # "name_a/name_b" of every pair in contact
# Contact physics (racoon_dynamics.contact): every pair that penetrated at any 1-kHz step of the period,
# with its deepest penetration and the contact force's magnitude at that step. Empty: no contact.
string[] touched                      # "name_a/name_b"
float64[] touched_depth               # [m] > 0
float64[] touched_force               # [N]
uint32 contact_events                 # since the last reset: how many times a pair began to touch
float64 deepest_contact               # [m] since the last reset: the deepest penetration (0: none)
