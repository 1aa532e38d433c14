"""The paper's physics: the SRM radial force (eqs. 1-18), the 3-DOF and 5-DOF IWM-suspension
models (eqs. 19-20), ISO 8608 roads, the fixed-step kernel and plant, whole runs and batches,
the exact stationary (spectral) RMS, the outputs' metrics and limits, and a run as a user
names it (``scenario``)."""
