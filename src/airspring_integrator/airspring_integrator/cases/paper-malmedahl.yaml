# Paper Sec. 3.3.2 / Fig. 9 (after Malmedahl): off-road vehicle suspension, linear spring and
# damper, Ms = 340 kg, Cs = 2.25 kN s/m, Ks = 31.2 kN/m, step force F0 = Ms a0 = 340 x 8 = 2720 N.
/**:
  ros__parameters:
    case: paper-malmedahl
    model: linear
    stiffness: 31200.0
    mass: 340.0
    damping: 2250.0
    load: step
    force: 2720.0
    dt: 0.001
    duration: 1.0
