"""The paper's physics, open loop: the SRM radial force (eqs. 1-18), the 3-DOF and 5-DOF
IWM-suspension models (eqs. 19-20), ISO 8608 roads and coherent tracks, the fixed-step
kernels of the quarter car and the full car and the quarter car's plant stepper, the exact
stationary (spectral) RMS, the outputs' metrics and limits, ISO 2631-1 comfort. No law: what
commands the dampers is ``control``; the two run together in ``sim``."""
