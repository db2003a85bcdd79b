"""Path planning on weighted grids (used by the RTILE baseline, paper Secs. 2.8, 3.3, 3.5).

Public API::

    from convexterrain import planning
    T = planning.navigation_function(cost, goal)    # E* wavefront, np.inf where unreachable
    path = planning.trace(T, start)                 # [(row, col), ...] by gradient descent
    nav = planning.IncrementalNavigation(cost, goal); nav.set_cost(new_cost)   # replanning

plus the cost adjustment of Eqs. (26)–(28) with its dilation and smoothing
(:mod:`.costs`) and the path follower of Eqs. (16)–(20) (:mod:`.follower`).
"""

from .navigation import IncrementalNavigation, navigation_function
from .trace import trace

__all__ = ["IncrementalNavigation", "navigation_function", "trace"]
