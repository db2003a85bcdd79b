"""Robot logs in: ROS 1 bags and ROS 2 bag folders to a :class:`~convexterrain.TerrainDataset`.

:func:`import_bag` reads a bag with ``rosbags`` (the ``ros`` extra) and turns it into rows
through the same feature path as the simulator (:mod:`convexterrain.features.frames`);
:func:`read_labels` reads the ``LABELS.csv`` that says which terrain each stretch of the bag
is; :func:`write_runs_bag` writes simulated runs as a bag, to try the importer without a robot.
"""

from .labels import Segment, read_labels, write_labels
from .rosbag import Topics, import_bag
from .writer import write_runs_bag

__all__ = ["Segment", "Topics", "import_bag", "read_labels", "write_labels", "write_runs_bag"]
