"""The stance leg (beyond the paper): a gait trial's joint moments from its motion, its ground reaction and its
pelvis's motion (:mod:`~exo_pin.stance.moments`), on disk (:mod:`~exo_pin.stance.outputs`), against normative
bands (:mod:`~exo_pin.stance.normative`) and against the drives (:mod:`~exo_pin.stance.envelope`)."""
