"""The terrain: heightfields and their look-up (:mod:`.heightfield`), terrain families
named by one string (:mod:`.family`). Pure: numpy, scipy and numba only."""
