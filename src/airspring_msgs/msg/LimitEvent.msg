# A safety limit or fault that stopped a pseudo-dynamic test before a command was sent.

# The test holds its last stroke and waits for the operator.
uint8 ACTION_HOLD = 0
# The test is aborted.
uint8 ACTION_ABORT = 1

std_msgs/Header header

# Step whose command or measurement tripped the limit.
uint64 step

# Name of the limit parameter, e.g. "max_stroke", or of the fault, e.g. "watchdog".
string limit

# Offending value, in the unit of the limit (m, N or Pa gauge; s for timeouts).
float64 value

# The limit it was checked against, same unit.
float64 threshold

# One of the ACTION_* constants.
uint8 action

# Human-readable reason naming the limit, the value and the unit.
string reason
