# tune: hybrid gains (N s/m) chosen (from the direct search) by the rule:
#   the largest worst ratio of improvement to the paper's Table 5 improvement over SMA, TD, SD and MGD (the point closest to Table 5)
#   (written by: tune --out docs/results/tune)
# improvements against passive (%), tuning road: SMA 25.9, TD 5.6, SD 11.9, MGD 19.2
#   fresh seeds (8 C roads of 60 s): SMA 25.8, TD 5.2, SD 11.9, MGD 19.2
# lqr_*: the clipped-optimal law's full-state LQR weights, searched by the same rule; fresh seeds: SMA 29.9, TD 4.9, SD 9.8, MGD 22.0
c_sp: 578.1
c_dp: 513.7
c_sky1: 4433.7
c_sky2: 1844.6
c_grd: 340.2
lqr_rho_td: 0.521
lqr_rho_mgd: 0.7242
lqr_rho_sd: 0.4491
lqr_r: 0.5514
