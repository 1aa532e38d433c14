# The preview law's weights tuned for each preview time and damper lag (beyond the paper).
# Each entry: `tune --law preview --preview S [--lag L]` (30 s of C road, seed 1, 400 evaluations),
# then checked on 8 fresh C roads of 60 s (seeds 1001-1008), simulated 2026-12-23;
# read by control.gains.tuned_preview (table5 --preview). config/gains.yaml's preview_* are the 0.5 s set.
tuned:
  # tune --law preview --preview 0: fresh SMA 29.9, TD 4.7, SD 9.6, MGD 22.1 % (worst ratio 0.736)
  - {preview_s: 0, lag_s: 0, rho_td: 0.5587, rho_sd: 0.4056, rho_mgd: 0.7941, r: 0.3126}
  # tune --law preview --preview 0.05: fresh SMA 33.4, TD 12.4, SD 11.0, MGD 24.7 % (worst ratio 0.959)
  - {preview_s: 0.05, lag_s: 0, rho_td: 0.1302, rho_sd: 0.3428, rho_mgd: 0.7435, r: 0.8628}
  # tune --law preview --preview 0.1: fresh SMA 36.2, TD 11.4, SD 11.9, MGD 27.1 % (worst ratio 1.042)
  - {preview_s: 0.1, lag_s: 0, rho_td: 0.07102, rho_sd: 0.2612, rho_mgd: 0.6226, r: 1.969}
  # tune --law preview --preview 0.2: fresh SMA 38.8, TD 9.3, SD 17.6, MGD 29.1 % (worst ratio 1.116)
  - {preview_s: 0.2, lag_s: 0, rho_td: 0.04487, rho_sd: 0.1729, rho_mgd: 1.145, r: 2.207}
  # tune --law preview --preview 0.3: fresh SMA 40.0, TD 15.3, SD 17.2, MGD 29.9 % (worst ratio 1.148)
  - {preview_s: 0.3, lag_s: 0, rho_td: 0.1545, rho_sd: 0.1052, rho_mgd: 0.9752, r: 3.318}
  # tune --law preview --preview 0.5: fresh SMA 40.3, TD 15.5, SD 21.0, MGD 30.2 % (worst ratio 1.158)
  - {preview_s: 0.5, lag_s: 0, rho_td: 0.1583, rho_sd: 0.1594, rho_mgd: 1.065, r: 2.988}
  # tune --law preview --preview 1: fresh SMA 40.5, TD 14.9, SD 21.4, MGD 30.4 % (worst ratio 1.165)
  - {preview_s: 1, lag_s: 0, rho_td: 0.1471, rho_sd: 0.1445, rho_mgd: 1.241, r: 2.52}
  # tune --law preview --preview 0 --lag 0.01: fresh SMA 17.1, TD 3.0, SD 16.3, MGD 12.6 % (worst ratio 0.466)
  - {preview_s: 0, lag_s: 0.01, rho_td: 0.01157, rho_sd: 0.9797, rho_mgd: 0.1586, r: 1.996}
  # tune --law preview --preview 0.05 --lag 0.01: fresh SMA 18.1, TD 11.1, SD 6.4, MGD 14.3 % (worst ratio 0.522)
  - {preview_s: 0.05, lag_s: 0.01, rho_td: 0.6042, rho_sd: 0.6016, rho_mgd: 1.176, r: 7.911}
  # tune --law preview --preview 0.1 --lag 0.01: fresh SMA 20.1, TD 12.2, SD 9.0, MGD 15.9 % (worst ratio 0.578)
  - {preview_s: 0.1, lag_s: 0.01, rho_td: 0.47, rho_sd: 0.4146, rho_mgd: 1.059, r: 6.339}
  # tune --law preview --preview 0.2 --lag 0.01: fresh SMA 22.3, TD 13.3, SD 10.8, MGD 17.5 % (worst ratio 0.640)
  - {preview_s: 0.2, lag_s: 0.01, rho_td: 0.5024, rho_sd: 0.3298, rho_mgd: 1.399, r: 9.62}
  # tune --law preview --preview 0.3 --lag 0.01: fresh SMA 23.4, TD 14.0, SD 19.8, MGD 17.8 % (worst ratio 0.671)
  - {preview_s: 0.3, lag_s: 0.01, rho_td: 0.5604, rho_sd: 0.537, rho_mgd: 1.292, r: 8.117}
  # tune --law preview --preview 0.5 --lag 0.01: fresh SMA 23.9, TD 13.8, SD 18.8, MGD 17.7 % (worst ratio 0.686)
  - {preview_s: 0.5, lag_s: 0.01, rho_td: 0.5109, rho_sd: 0.5435, rho_mgd: 1.324, r: 9.769}
  # tune --law preview --preview 1 --lag 0.01: fresh SMA 23.4, TD 14.5, SD 18.2, MGD 18.1 % (worst ratio 0.673)
  - {preview_s: 1, lag_s: 0.01, rho_td: 0.7094, rho_sd: 0.5027, rho_mgd: 1.691, r: 9.75}
