# Diagnostics of one motion-controller step (NMPC or RMAC, thesis ch. 5).

uint8 QP_SOLVED = 0              # all constraints held
uint8 QP_SOLVED_RELAXED = 1      # solved after softening soft constraint sets (see constraint_softened)
uint8 QP_MAX_ITERATIONS = 2      # iteration limit reached; best iterate used
uint8 QP_FAILED = 3              # no usable solution; the safe fallback control was applied
uint8 QP_NOT_USED = 4            # controller without a QP (e.g. RMAC)

std_msgs/Header header                 # stamp: simulated time of the step [s]
string controller                      # "nmpc" or "rmac"
float64 solve_time_ms                  # wall time of the whole step [ms]
float64 model_time_ms                  # wall time: model, feedback linearisation [ms]
float64 condense_time_ms               # wall time: condensed prediction matrices and cost [ms]
float64 constraints_time_ms            # wall time: constraint assembly [ms]
float64 qp_time_ms                     # wall time: QP solve [ms]
uint32 qp_iterations                   # iterations of the QP solver
uint8 qp_status                        # one of QP_*
string[] constraint_classes            # class names, e.g. "torque", "joint_position", "collision", "singularity"
uint32[] constraint_active             # per class: active (binding) constraints this step
uint32[] constraint_softened           # per class: constraints relaxed by slack this step
float64 min_distance                   # smallest link-obstacle distance considered [m]
float64 min_singular_value             # smallest singular value of the task Jacobian [-]
geometry_msgs/Point[] predicted_end_effector_path # predicted tool positions over the horizon, in "world" [m]
