"""Air-spring physics and the simulated test rig of airspring."""
