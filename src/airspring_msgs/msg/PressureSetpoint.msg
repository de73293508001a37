# Bellows pressure set-point for one step of a pseudo-dynamic test.
#
# Sent by the integrator to the pressure controller: the gas-law pressure for the stroke commanded at
# step `step` (p V^n = p0 V0^n, evaluated on absolute pressure and sent as gauge).

std_msgs/Header header

# Index of the step this set-point belongs to.
uint64 step

# Target pressure inside the bellows, GAUGE (relative to ambient) [Pa].
float64 pressure_gauge

# Id of the test this command belongs to (airspring run creates one per test; not secret).
string test_id

# HMAC-SHA256 tag over the type name, test_id, the fully qualified topic and the fields above
# (airspring_core.auth), keyed with the test's secret: rigs, bridges and pressure controllers
# refuse a command without a valid one. All zero when the test runs without authentication.
uint8[32] tag
