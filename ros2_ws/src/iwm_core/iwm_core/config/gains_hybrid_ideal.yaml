# tune: hybrid-ideal gains (N s/m) chosen (from the direct search) by the rule:
#   the largest worst ratio of improvement to the paper's Table 5 improvement over SMA, TD, SD and MGD (the point closest to Table 5)
# improvements against passive (%), tuning road: SMA 34.0, TD 7.1, SD 10.5, MGD 25.3
#   fresh seeds (8 C roads of 60 s): SMA 34.1, TD 7.1, SD 9.9, MGD 24.8
# lqr_*: weights of the clipped-optimal reference law
c_sp: 268.5
c_dp: 1406.6
c_sky1: 3364.6
c_sky2: 531.3
c_grd: 646.7
lqr_rho_td: 1.0
lqr_rho_mgd: 2.0
lqr_rho_sd: 0.05
lqr_r: 0.001
