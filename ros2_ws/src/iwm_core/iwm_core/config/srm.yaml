# Switched reluctance in-wheel motor data, SI units. The paper gives the model (eqs. 6-18)
# but none of these numbers: each is an assumption, stated with its reason.
srm:
  N_r:   {value: 6,  unit: "-", source: "paper sec. 2.1: four-phase 8/6 machine"}
  q:     {value: 4,  unit: "-", source: "paper sec. 2.1: four-phase 8/6 machine"}
  a_n:   {value: [0.045, -6.0e-4], unit: "H, H/A", source: "assumed: aligned inductance of a small 8/6 SRM with mild saturation"}
  b_n:   {value: [0.025, -2.0e-4], unit: "H, H/A", source: "assumed: midway inductance, between L_a and L_u"}
  L_u:   {value: 0.008, unit: H, source: "assumed: unaligned inductance, about L_a/5 as usual for 8/6 machines"}
  l_g:   {value: 1.0e-3, unit: m, source: "assumed: 1 mm, the large end for in-wheel SRMs (tolerates wheel-hub loads)"}
  delta: {value: 0.2618, unit: rad, source: "assumed: 15 deg pole overlap of an 8/6 machine"}
  i_ref: {value: 6.8, unit: A, source: "assumed light-load chopping current, chosen so the mean negative stiffness (about 0.58e6 N/m) raises MGD by about 9 %, the mean rise the paper's Tables 2 and 4 show over the linear model (NOTES.md): 9 % traditional, 13 % DVA before, 3 % DVA after optimisation"}
  theta_on:  {value: 0.7853981633974483, unit: rad, source: "assumed: 45 deg electrical after unaligned"}
  theta_off: {value: 2.356194490192345,  unit: rad, source: "assumed: 135 deg electrical, a 90 deg window so the four phases tile the period"}
  r_w:   {value: 0.3, unit: m, source: "assumed: wheel rolling radius of a passenger car"}
  beta_spacing: {value: 0.7853981633974483, unit: rad, source: "8/6 geometry: eight stator poles 45 deg apart, two per phase; the paper's (k-1)pi/2 would put phases 1 and 3 on one axis"}
  stiffness_margin: {value: 0.5, unit: "-", source: "assumed design rule: peak negative stiffness at most half the bearing stiffness"}
