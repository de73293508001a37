# Paper Sec. 3.3.3 / Fig. 11: the toroidal bellows of Sec. 2 (r = 50 mm, R = 200 mm,
# p0 = 2 bar gauge) under a suddenly applied 10 kN load on a virtual mass of 50 kg, no damper,
# isothermal gas law (the paper's choice "only for testing the solution"), dt = 1 ms.
# The paper's Sec. 3.3.3 numbers come from its printed equations (Eq. 7/12, area growing with
# stroke) with the gas law on gauge pressure; the derived membrane model (model: membrane) is
# softer and a 10 kN step would compress it past its 100 mm height. See docs/paper-reproduction.md.
/**:
  ros__parameters:
    case: paper-step-10kN
    model: membrane_as_printed
    p_ambient: 0.0
    meridian_radius: 0.05
    ring_radius: 0.2
    p0_gauge: 200000.0
    gamma: 1.0
    mass: 50.0
    damping: 0.0
    load: step
    force: 10000.0
    dt: 0.001
    duration: 0.2
    # At the peak the spring carries 50.2 kN (25.8 kN preload + 24.4 kN): just beyond the paper's
    # 50 kN machine, which is why the paper restricted its physical test to 20 mm. The virtual
    # rig of this case has a 100 kN load cell and force limit.
    load_cell_capacity: 100000.0
    max_force: 100000.0
