"""Time integration of the virtual suspension and the airspring command line."""
