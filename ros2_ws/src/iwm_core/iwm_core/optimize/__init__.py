"""Searches that run the closed loop: cuckoo search and the matching of suspension and absorber
(paper sec. 3), the Pareto tuning of the laws' gains (eq. 36) and its checks on fresh roads."""
