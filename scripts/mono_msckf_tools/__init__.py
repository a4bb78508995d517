"""Python tools of mono_msckf: the EuRoC-format simulator (simulate), trajectory evaluation
(evaluate) and the ASL-to-bag converter (euroc_to_bag).

Conventions (same as the C++ core): Hamilton quaternions stored w first, q_w_b rotates body
vectors into the world, positions are the body origin in the world, times in seconds (float) or
nanoseconds (int) where the name says _ns. World z is up, gravity is (0, 0, -9.81).
"""
