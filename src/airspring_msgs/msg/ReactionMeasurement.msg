# Restoring force of the specimen measured at the hold of one step.
#
# Published by the rig once the actuator holds the commanded stroke of step `step`. Stroke and force are
# sampled at the same instant (LVDT and load cell), so they share one message.
#
# Sign convention: compression stroke and compressive force are positive.

std_msgs/Header header

# Index of the step whose command this measurement answers.
uint64 step

# Measured actuator stroke (LVDT), compression positive [m].
float64 stroke

# Restoring force of the spring (load cell), compression positive [N].
float64 force

# Id of the test this measurement belongs to (the test_id of the command it answers; not secret).
string test_id

# HMAC-SHA256 tag over the type name, test_id, the fully qualified topic and the fields above
# but the header (airspring_core.auth), keyed with the test's secret: the integrator refuses a
# measurement without a valid one. All zero when the test runs without authentication.
uint8[32] tag
