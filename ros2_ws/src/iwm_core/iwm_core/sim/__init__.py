"""The closed loop: a plant (``physics``) and its law (``control``) run together, offline in
the batch kernels or a step at a time for the nodes; the scenarios that name a run."""
