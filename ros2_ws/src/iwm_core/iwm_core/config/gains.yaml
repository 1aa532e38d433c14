# Shipped gains of the semi-active laws (N s/m), each chosen by the rule:
#   the largest worst ratio of improvement to the paper's Table 5 improvement over SMA, TD, SD and MGD (the point closest to Table 5)
# c_*: the hybrid law's, from the direct search of `tune` (30 s of C road, seed 1)
#   improvements against passive (%), tuning road: SMA 25.9, TD 5.6, SD 11.9, MGD 19.2
#   fresh seeds (8 C roads of 60 s): SMA 25.8, TD 5.2, SD 11.9, MGD 19.2 (worst ratio 0.740)
#   (`tune --duration 120` chose c_sp 459, c_dp 633, c_sky1 3998, c_sky2 1786, c_grd 466: 0.733 on the fresh seeds, not shipped)
# lqr_*: the clipped-optimal law's full-state LQR weights, from `tune --duration 120` (10.5 min here, 2026-12-16)
#   fresh seeds (8 C roads of 60 s): SMA 29.6, TD 5.7, SD 9.2, MGD 22.1 (worst ratio 0.852: the best semi-active law shipped)
c_sp: 578.1
c_dp: 513.7
c_sky1: 4433.7
c_sky2: 1844.6
c_grd: 340.2
lqr_rho_td: 0.6547
lqr_rho_mgd: 0.727
lqr_rho_sd: 0.4096
lqr_r: 0.8023
# preview_*: the preview law's weights and preview time (beyond the paper), from
#   `tune --law preview --preview 0.5` (30 s of C road, seed 1; 57 s here, 2026-12-23)
#   fresh seeds (8 C roads of 60 s): SMA 40.3, TD 15.5, SD 21.0, MGD 30.2 (worst ratio 1.158)
preview_rho_td: 0.1583
preview_rho_sd: 0.1594
preview_rho_mgd: 1.065
preview_r: 2.988
preview_s: 0.5
