# Paper Sec. 3.4 / Fig. 13: a commercial double-bellows spring (flange diameter 160 mm),
# p0 = 4 bar gauge, V0 = 6.2 L, adiabatic n = 1.3, virtual mass 100 kg, no damping, 1500 N step.
# The spring is the volume table shipped with airspring_rig_sim (a representative table, see
# its header: the manufacturer's data are not public).
/**:
  ros__parameters:
    case: paper-numatics
    model: table
    p0_gauge: 400000.0
    gamma: 1.3
    v0: 0.0062
    mass: 100.0
    damping: 0.0
    load: step
    force: 1500.0
    dt: 0.001
    duration: 0.5
