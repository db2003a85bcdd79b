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
* :mod:`.run`: one run.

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
from .rover import Rover, RoverGeometry
from .rover_world import ROVER_TERRAINS, RoverWorld
from .run import Run, simulate_run
from .terrain import TERRAINS, MixedTerrain, TerrainParams, mix

__all__ = [
    "Frame",
    "MixedTerrain",
    "ROVER_TERRAINS",
    "Rover",
    "RoverGeometry",
    "RoverWorld",
    "Run",
    "TERRAINS",
    "TerrainParams",
    "mix",
    "simulate_run",
]
