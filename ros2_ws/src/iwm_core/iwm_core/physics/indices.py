"""Named positions shared by the models, the kernel and the laws (python-control's
``input_index`` idea): no ``idx[4]`` in three files.

``LumpedModel.output_indices()`` gives, at these positions, where the named bodies sit in a
model's displacement vector (the kernels' ``idx`` array); damper coefficients are ordered
suspension first, absorber second (the traditional model has only the first).
"""

__all__ = ["ABSORBER", "AXLE", "BODY", "ROTOR", "STATOR", "SUSPENSION", "TYRE"]

# positions in output_indices() / idx
BODY = 0  # the sprung mass
AXLE = 1  # the unsprung body the dampers' lower ends sit on
TYRE = 2  # the body on the tyre spring
ROTOR = 3
STATOR = 4
# positions in a coefficient vector
SUSPENSION = 0
ABSORBER = 1
