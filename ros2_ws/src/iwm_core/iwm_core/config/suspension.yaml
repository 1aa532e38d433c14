# IWM-suspension parameters, SI units. Source: the paper's Table 1 unless stated.
# Each entry: value, unit, source. Flat override files (simulate --params) use the same keys.
traditional:            # eq. 19, 3 DOF
  m_b:  {value: 350.0,     unit: kg,    source: "paper Table 1"}
  k_s:  {value: 24000.0,   unit: N/m,   source: "paper Table 1"}
  c_s:  {value: 2200.0,    unit: N*s/m, source: "paper Table 1"}
  m_sa: {value: 30.0,      unit: kg,    source: "paper Table 1 (stator + axle)"}
  k_sa: {value: 7.0e6,     unit: N/m,   source: "paper Table 1 (bearing)"}
  m_wa: {value: 40.0,      unit: kg,    source: "paper Table 1 (rotor + tyre)"}
  k_t:  {value: 220000.0,  unit: N/m,   source: "paper Table 1"}
dva:                    # eq. 20, 5 DOF
  m_b:  {value: 350.0,     unit: kg,    source: "paper Table 1"}
  k_s:  {value: 24000.0,   unit: N/m,   source: "paper Table 1"}
  c_s:  {value: 2200.0,    unit: N*s/m, source: "paper Table 1"}
  m_r:  {value: 25.0,      unit: kg,    source: "paper Table 1"}
  k_b:  {value: 7.0e6,     unit: N/m,   source: "paper Table 1 (bearing)"}
  m_s:  {value: 20.0,      unit: kg,    source: "paper Table 1"}
  k_d:  {value: 50000.0,   unit: N/m,   source: "paper Table 1"}
  c_d:  {value: 2000.0,    unit: N*s/m, source: "paper Table 1 (printed N/m there; it is a damping)"}
  m_k1: {value: 10.0,      unit: kg,    source: "paper Table 1 (axle)"}
  k_sa: {value: 7.0e6,     unit: N/m,   source: "paper Table 1 (axle to wheel; the traditional bearing value)"}
  m_w1: {value: 15.0,      unit: kg,    source: "paper Table 1 (tyre + rim)"}
  k_t:  {value: 220000.0,  unit: N/m,   source: "paper Table 1"}
