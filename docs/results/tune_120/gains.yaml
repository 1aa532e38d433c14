# tune: hybrid gains (N s/m) chosen (from the direct search) by the rule:
#   the largest worst ratio of improvement to the paper's Table 5 improvement over SMA, TD, SD and MGD (the point closest to Table 5)
#   (written by: tune --duration 120 --out docs/results/tune_120)
# improvements against passive (%), tuning road: SMA 25.2, TD 5.1, SD 11.9, MGD 18.7
#   fresh seeds (8 C roads of 60 s): SMA 25.5, TD 5.3, SD 12.1, MGD 19.3
# lqr_*: the clipped-optimal law's full-state LQR weights, searched by the same rule; fresh seeds: SMA 29.6, TD 5.7, SD 9.2, MGD 22.1
c_sp: 458.9
c_dp: 632.6
c_sky1: 3998.1
c_sky2: 1786.1
c_grd: 466.1
lqr_rho_td: 0.6547
lqr_rho_mgd: 0.727
lqr_rho_sd: 0.4096
lqr_r: 0.8023
