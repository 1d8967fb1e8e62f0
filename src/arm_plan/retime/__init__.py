"""Retiming a plan to its joint limits, its path unchanged.

- :mod:`.scaling`: ``retime`` itself: ``--retime none``, ``uniform``, ``optimal`` or the deprecated
  ``segments``, the refusals (order-1 jumps, gravity beyond an effort limit) and the summary lines;
- :mod:`.problem`: the fixed parts of one retiming, its result (``Retimed``) and its errors;
- :mod:`.uniform`: one time scale k on every duration, the smallest meeting every limit;
- :mod:`.segments`: one duration per segment (deprecated), backed off towards uniform to stay clear;
- :mod:`.chain_scaling`: the uniform scale of an arm of 3 or more joints (tip and free directions);
- :mod:`.optimal`: the fastest monotone time law along the path (TOPP-RA's reachability analysis)
  within every joint's velocity, acceleration and effort limit;
- :mod:`.path_constraints`: that law's constraint rows along the path (joints, tip polygon, grid);
- :mod:`.reachability`: TOPP-RA's backward and forward passes on those rows, in closed form.
"""
