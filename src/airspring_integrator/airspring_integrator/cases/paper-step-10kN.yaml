# Paper Sec. 3.3.3 / Fig. 11: the toroidal bellows of Sec. 2 (r = 50 mm, R = 200 mm,
# p0 = 2 bar gauge) under a suddenly applied 10 kN load on a virtual mass of 50 kg, no damper,
# isothermal gas law (the paper's choice "only for testing the solution"), dt = 1 ms.
/**:
  ros__parameters:
    case: paper-step-10kN
    model: membrane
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
