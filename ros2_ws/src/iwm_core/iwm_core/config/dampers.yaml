# Semi-active damper ranges (eq. 31), SI units. The paper gives none: assumed, with reasons.
dampers:
  suspension:
    c_min: {value: 300.0,  unit: N*s/m, source: "assumed: residual damping of a magnetorheological car damper, field off"}
    c_max: {value: 6000.0, unit: N*s/m, source: "assumed: about 3x the passive Table 1 value, usual MR range"}
    f_max: {value: 4000.0, unit: N,     source: "assumed: peak force of a passenger-car MR damper"}
  absorber:
    c_min: {value: 200.0,  unit: N*s/m, source: "assumed: field-off damping of a small in-wheel MR damper"}
    c_max: {value: 4000.0, unit: N*s/m, source: "assumed: 2x the Table 1 absorber damping"}
    f_max: {value: 2500.0, unit: N,     source: "assumed"}
