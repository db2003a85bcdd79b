"""Simulated terrain runs standing in for the TRAL robot's data (TRAL paper Sec. V-A).

The paper's data (a Clearpath Jackal with an RGB-D camera and proprioceptive sensors on
concrete, grass, mud, pebble and rock) are not public. This package simulates them from
physics, so that the pipeline runs from raw sensor streams to the feature matrix:

* :mod:`.terrain`: physical parameters of the five terrains and their mixtures;
* :mod:`.heightfield`: procedural ground (fractal spectrum, stones, reflectance, sinkage);
* :mod:`.camera`: RGB-D rendering of the ground and the point cloud;
* :mod:`.vehicle`: drive with slip, ride over the wheel tracks, power, battery;
* :mod:`.expert`: the operator whose controls are the demonstrations;
* :mod:`.sensors`: native-rate streams and their linear resampling to 30 Hz;
* :mod:`.run`: one run;
* :mod:`.conditions`: camera / IMU noise, light spread, mixed-terrain share (difficulty sweeps).

Lidar scenes for the positive/unlabelled traversability baseline (PU paper Sec. V):
:mod:`.lidar_scene` (2.5-D scenes with per-material remission), :mod:`.lidar_worlds` (the
campus and the forest track), :mod:`.lidar` (a rotating multi-beam lidar, ray-cast),
:mod:`.lidar_robot` (Robot1, Robot2 and their ground truth), :mod:`.lidar_operator` (the
operator's drive), :mod:`.lidar_track` (a recorded drive: registered scans, footprint labels).

Datasets (runs → frames → features → :class:`~convexterrain.TerrainDataset`) are built
above both this package and :mod:`convexterrain.features`, by
:func:`convexterrain.repro.simulate_dataset` and :func:`convexterrain.repro.default_dataset`.

What is modelled and what is not is listed in ``README.md`` next to this file and in
each module's docstring. The physics was written first and is not adjusted to favour any
method.

Public API::

    TERRAINS                      # name -> TerrainParams (concrete, grass, mud, pebble, rock)
    simulate_run(terrain, seed, duration=None, width=640, height=480, keep_frames=None) -> Run
    RoverWorld(background, patches, seed), Rover(world, pose)   # the RTILE rover (rover_world.py, rover.py)
"""

from .camera import Frame
from .conditions import SensingConditions
from .lidar import Lidar
from .lidar_robot import ROBOT1, ROBOT2, RobotSpec
from .lidar_track import LidarTrack, record_track
from .lidar_worlds import campus_scene, forest_scene
from .rover import Rover, RoverGeometry
from .rover_world import ROVER_TERRAINS, RoverWorld
from .run import Run, simulate_run
from .terrain import TERRAINS, MixedTerrain, TerrainParams, mix

__all__ = [
    "ROBOT1",
    "ROBOT2",
    "Frame",
    "Lidar",
    "LidarTrack",
    "RobotSpec",
    "campus_scene",
    "forest_scene",
    "record_track",
    "MixedTerrain",
    "ROVER_TERRAINS",
    "Rover",
    "RoverGeometry",
    "RoverWorld",
    "Run",
    "SensingConditions",
    "TERRAINS",
    "TerrainParams",
    "mix",
    "simulate_run",
]
