"""Control of the semi-active dampers: the laws (skyhook, groundhook, hybrid eqs. 29-35,
clipped-optimal), their gains, the LQR design, the Pareto tuning of the hybrid coefficients
(eq. 36) and the active H2 bound."""
