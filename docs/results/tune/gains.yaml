# tune: hybrid gains (N s/m) chosen on the Pareto front by the rule:
#   max over the feasible front of the smallest improvement among SMA, TD, SD, MGD
# improvements against passive (%): SMA 27.0, TD 7.3, SD 10.3, MGD 11.9
# lqr_*: weights of the clipped-optimal reference law
c_sp: 426.2
c_dp: 1147.0
c_sky1: 2884.0
c_sky2: 186.4
c_grd: 495.6
lqr_rho_td: 1.0
lqr_rho_mgd: 2.0
lqr_rho_sd: 0.05
lqr_r: 0.001
