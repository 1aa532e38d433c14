# tune: hybrid gains (N s/m) chosen (from the direct search) by the rule:
#   the largest worst ratio of improvement to the paper's Table 5 improvement over SMA, TD, SD and MGD (the point closest to Table 5)
# improvements against passive (%), tuning road: SMA 25.9, TD 5.6, SD 11.9, MGD 19.2
#   fresh seeds (8 C roads of 60 s): SMA 25.8, TD 5.2, SD 11.9, MGD 19.2
# lqr_*: weights of the clipped-optimal reference law
c_sp: 578.1
c_dp: 513.7
c_sky1: 4433.7
c_sky2: 1844.6
c_grd: 340.2
lqr_rho_td: 1.0
lqr_rho_mgd: 2.0
lqr_rho_sd: 0.05
lqr_r: 0.001
