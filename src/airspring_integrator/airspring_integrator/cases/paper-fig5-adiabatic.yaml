# Paper Sec. 2.4 / Fig. 5: single-cell toroidal bellows compressed to half its height,
# adiabatic. r = 50 mm, R = 200 mm, p0 = 2 bar gauge, stroke 0..50 mm in 5 mm steps
# (2.5 mm of the ovalization amplitude a; stroke s = 2a).
/**:
  ros__parameters:
    case: paper-fig5-adiabatic
    model: membrane
    meridian_radius: 0.05
    ring_radius: 0.2
    p0_gauge: 200000.0
    gamma: 1.3
    curve_stroke: 0.05
    curve_increment: 0.005
