# Displacement command for one step of a pseudo-dynamic test.
#
# Sent by the integrator to the rig (simulated or hardware): move the actuator to `stroke` and hold it
# there until the reaction for this step has been measured. It is a set-point for a static hold, not a
# trajectory sample: the rig may take as long as it needs to reach it.
#
# Sign convention: compression of the spring is positive (the paper's convention).

std_msgs/Header header

# Index of the integration step this command belongs to (0 = initial state, then 1, 2, ...).
uint64 step

# Virtual (integration) time of this step [s]. Not wall-clock time.
float64 time

# Target actuator stroke: relative displacement of the spring's flanges, compression positive [m].
float64 stroke

# Id of the test this command belongs to (airspring run creates one per test; not secret).
string test_id

# HMAC-SHA256 tag over the type name, test_id, the fully qualified topic and the fields above
# (airspring_core.auth), keyed with the test's secret: rigs, bridges and pressure controllers
# refuse a command without a valid one. All zero when the test runs without authentication.
uint8[32] tag
