"""Hardware bridge: airspring rig interfaces backed by real devices."""
