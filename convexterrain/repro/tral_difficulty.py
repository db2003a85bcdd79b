"""Settings of the TRAL difficulty sweep (issue 15), fixed before any method was run on them.

The sweep asks how the Sec. V conclusions move when the sensing gets harder. It scales the
four physical sources of difficulty of :class:`~convexterrain.sim.conditions.SensingConditions`
together, one *difficulty level* per row of :data:`LEVELS`, so the figure has one axis:

=====  ============  ===================  ===========  =========
level  camera_noise  illumination_spread  mixed_share  imu_noise
=====  ============  ===================  ===========  =========
0      1             1                    0            1
1      2             1.5                  0.2          2
2      4             2                    0.4          4
3      8             2.5                  0.6          8
=====  ============  ===================  ===========  =========

Why these values (from the simulator's physics, :mod:`convexterrain.sim`):

* level 0 is the default simulator (the one of Tables I and II);
* camera noise: the default colour noise is ``sqrt(4e-4 L + 2e-5)`` in linear units, about
  1 % of full scale at mid grey, a good sensor in daylight; doubling per level to 8× (about
  9 % at mid grey, a cheap sensor at high gain) spans the range of real RGB-D cameras.
  The depth noise (1.2 mm + 1.9 mm (z − 0.4)², structured light) is scaled by the same
  factor: at 8× it is ≈ 4 cm at 2 m, the behaviour of a low-cost sensor in sunlight;
* illumination: outdoors the run-to-run light intensity spans 0.75–1.15 (±21 %, broken
  cloud); 2.5× gives 0.45–1.45 (±53 %, thin overcast to full sun: the dimmest run gets about half
  the default mean light); indoors 0.8–1.0 becomes 0.65–1.15;
* mixed terrain: up to 60 % of the outdoor runs cross patches of a second outdoor terrain
  (30 % of the ground, ~2 m patches) while keeping the dominant terrain's label, as a
  survey of natural ground would (paths cross grass, mud lies between pebbles);
* IMU noise: the default accelerometer white noise is 0.04 + 0.03 |v| m/s² per 100 Hz
  sample (≈ 4 mg/√Hz, a rigidly mounted MEMS part), the gyroscope 0.004 rad/s; doubling per
  level to 8× is a consumer part on a soft mount, where vibration and noise mask the
  terrain's ride signature.

Datasets of the sweep: the default simulator's design at half the size so four of them
can be built on a shared machine — 10 runs per terrain, 2000 instances, 320 × 240 frames,
seed 0 (:data:`DATASET`). Level 0 is therefore *not* the dataset of Tables I and II but the
default simulator at this size (its numbers are the sweep's own reference).

Methods per level (:data:`METHODS`): the baselines, TRAL at the paper's λ and the reference
regressors except the group lasso and gradient boosting; the three λ variants and these two
(the costliest fits) are left out to keep the sweep affordable on a shared machine.
Gradient boosting was in the list first and was removed after the first folds of level 0
(three had completed) showed it took about 60 % of each fold's time (≈ 5 min per fold on
the loaded machine); only timings were looked at, no scores, and its rows of those folds
are discarded. Folds as in
Tables I and II (3 familiar, 5 unfamiliar). In the unfamiliar protocol, training runs whose
patches are of the held-out terrain are dropped (else that terrain would be seen in training).

These settings were committed before any method was run on them; they are not to be
changed after seeing results (the git history of this file is the evidence).
"""

from __future__ import annotations

from ..sim.conditions import SensingConditions

#: Difficulty level -> simulator conditions (module docstring).
LEVELS: tuple[SensingConditions, ...] = (
    SensingConditions(camera_noise=1.0, illumination_spread=1.0, mixed_share=0.0, imu_noise=1.0),
    SensingConditions(camera_noise=2.0, illumination_spread=1.5, mixed_share=0.2, imu_noise=2.0),
    SensingConditions(camera_noise=4.0, illumination_spread=2.0, mixed_share=0.4, imu_noise=4.0),
    SensingConditions(camera_noise=8.0, illumination_spread=2.5, mixed_share=0.6, imu_noise=8.0),
)

#: The sweep's datasets (each level): ``simulate_dataset`` arguments.
DATASET: dict = {"runs_per_terrain": 10, "seed": 0, "width": 320, "height": 240, "n_instances": 2000}

#: Table rows run at every level (names of the TRAL reproduction's tables).
METHODS: tuple[str, ...] = ("LfD", "SMAL", "NoChar", "TRAL", "GlobalMean", "OracleMean", "Ridge")

#: ``--quick``: the easiest and the hardest level on a tiny dataset (a smoke test, not a result).
QUICK_LEVELS: tuple[int, ...] = (0, 3)
#: The quick datasets keep the first QUICK_COLUMNS columns of every modality, as the quick reproduction does.
QUICK_COLUMNS = 4
QUICK_DATASET: dict = {"runs_per_terrain": 2, "seed": 0, "width": 96, "height": 72, "n_instances": 120,
                       "terrains": ("concrete", "grass", "mud", "pebble")}
