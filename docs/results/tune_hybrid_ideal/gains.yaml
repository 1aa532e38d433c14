# tune: hybrid-ideal gains (N s/m) chosen (from the direct search) by the rule:
#   the largest worst ratio of improvement to the paper's Table 5 improvement over SMA, TD, SD and MGD (the point closest to Table 5)
# improvements against passive (%), tuning road: SMA 33.4, TD 7.0, SD 10.3, MGD 24.8
#   fresh seeds (8 C roads of 60 s): SMA 33.4, TD 7.0, SD 10.3, MGD 24.8
# lqr_*: weights of the clipped-optimal reference law
c_sp: 865.3
c_dp: 859.9
c_sky1: 2816.5
c_sky2: 1168.8
c_grd: 81.3
lqr_rho_td: 1.0
lqr_rho_mgd: 2.0
lqr_rho_sd: 0.05
lqr_r: 0.001
