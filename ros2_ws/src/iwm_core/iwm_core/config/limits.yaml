# Limits the paper uses but does not give (sec. 3.1, eq. 36). SI units.
limits:
  stroke_limit: {value: 0.075, unit: m, source: "assumed: +-75 mm suspension travel to the bump stop, a usual passenger-car figure; the 3-sigma rule is 3 rms(SD) <= stroke_limit"}
  gap_limit:    {value: 1.0e-4, unit: m, source: "assumed: 10 % of the 1 mm air gap l_g; 3 rms(MGD) <= gap_limit"}
