# optimize: cuckoo-search optimum (N/m, N s/m); use with simulate --params
k_s: 14000.0
c_s: 1818.888
k_d: 22000.0
c_d: 679.957
