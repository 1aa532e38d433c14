"""Control of the semi-active dampers: the laws (skyhook, groundhook, hybrid eqs. 29-35,
clipped-optimal, preview; the car's body-modal skyhook), their ids and gains, a run's law
(``spec.Control``), the LQR and preview designs, the ceiling and the active H2 bound. Built on
``physics`` only; the closed loop that runs a law is ``sim``, the tuning that runs it is
``optimize.tuning``."""
