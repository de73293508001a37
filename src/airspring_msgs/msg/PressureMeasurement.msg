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

# Id of the test this measurement belongs to (the test_id of the command it answers; not secret).
string test_id

# HMAC-SHA256 tag over the type name, test_id, the fully qualified topic and the fields above
# but the header (airspring_core.auth), keyed with the test's secret: the integrator refuses a
# measurement without a valid one. All zero when the test runs without authentication.
uint8[32] tag
