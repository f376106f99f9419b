"""Figures, animation and reports: the top of the package, beside :mod:`myotendon.cli`.

Everything here is a function of results (nothing simulates, except the demo that runs the
library to report on it), drawn in one style (:mod:`~myotendon.viz.style`):

- :mod:`~myotendon.viz.plot`: muscles, element curves, trajectories and the experiments;
- :mod:`~myotendon.viz.coupled`: a coupled MuJoCo run (joint angles, forces, fibre lengths,
  moment arms) and :mod:`~myotendon.viz.animate`, its 2-D GIF;
- :mod:`~myotendon.viz.render`: videos of any coupled run or walk (MP4, GIF) rendered by
  MuJoCo offscreen;
- :mod:`~myotendon.viz.report`: the writers of the command line (CSV + PNG + JSON summary into
  a folder) and the demo's ``index.html``; :mod:`~myotendon.viz.arm_demo`, the arm of the demo.

>>> from myotendon import viz
>>> from myotendon.presets import geyer_herr_2010
>>> len(viz.plot_presets(geyer_herr_2010()).axes)
3
"""

from myotendon.viz.plot import (
    plot_curves,
    plot_experiment,
    plot_isokinetic,
    plot_isometric,
    plot_isotonic,
    plot_presets,
    plot_stimulus,
    plot_trajectory,
)
from myotendon.viz.style import save_figure

__all__ = ["plot_curves", "plot_experiment", "plot_isokinetic", "plot_isometric", "plot_isotonic",
           "plot_presets", "plot_stimulus", "plot_trajectory", "save_figure"]
