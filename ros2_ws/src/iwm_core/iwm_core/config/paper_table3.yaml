# The paper's Table 3 optimum (N/m, N s/m): the passive design of its Table 5.
# Use with: simulate --params <this file>; plant/controller nodes: -p params_file:=<this file>
k_s: 23192.0
c_s: 1680.0
k_d: 43179.0
c_d: 1440.0
