# Bellows pressure set-point for one step of a pseudo-dynamic test.
#
# Sent by the integrator to the pressure controller: the gas-law pressure for the stroke commanded at
# step `step` (p V^n = p0 V0^n, evaluated on absolute pressure and sent as gauge).

std_msgs/Header header

# Index of the step this set-point belongs to.
uint64 step

# Target pressure inside the bellows, GAUGE (relative to ambient) [Pa].
float64 pressure_gauge
