# Bellows pressure measured by the pressure controller for one step.
#
# Published once per set-point, when the regulator has settled (or given up settling: settled = false).

std_msgs/Header header

# Index of the step whose set-point this measurement answers.
uint64 step

# Measured pressure inside the bellows, GAUGE (relative to ambient) [Pa].
float64 pressure_gauge

# True when the pressure is within the controller's tolerance of the set-point.
bool settled
