# Limits the paper uses but does not give (sec. 3.1, eq. 36). SI units.
limits:
  stroke_limit: {value: 0.056, unit: m, source: "inferred from the paper: its Table 3 optimum sits at rms(SD) = 18.7 mm on road D (Table 4), and an optimum that did not move to the softest springs must have the constraint active there, so f_sd = 3 x 18.7 mm = 56 mm. 3 rms(SD) <= stroke_limit"}
  gap_limit:    {value: 1.0e-4, unit: m, source: "assumed: 10 % of the 1 mm air gap l_g; 3 rms(MGD) <= gap_limit"}
