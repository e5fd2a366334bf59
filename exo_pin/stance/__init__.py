"""The stance leg (beyond the paper): a gait trial's joint moments from its motion, its ground reaction and its
pelvis's motion (:mod:`~exo_pin.stance.moments`)."""
