"""Multi-modal terrain features (TRAL paper Sec. V-B): image, geometry, proprioception.

Every extractor returns a list of ``(modality_name, 1-D float array)`` blocks whose names
and lengths depend only on the :class:`FeatureConfig`, so that stacked frames form the
fixed-width X that TRAL's modality-wise norms work on.
"""

from ..timeseries import resample_linear
from .colour import colour_layout
from .config import FeatureConfig
from .geometry import ElevationMap, elevation_map, extract_geometry_features
from .image import extract_image_features
from .lbp import lbp_codes, lbp_histogram, uniform_lut
from .lidar_cells import ABLATIONS, PU_FEATURES, LocalMap, Vocabulary, build_local_map, lidar_cell_features
from .pipeline import MODALITIES, concatenate, extract_frame_features, modality_sizes
from .proprioception import band_energies, extract_imu_features, extract_odometry_features, slip_ratio

__all__ = [
    "ABLATIONS",
    "PU_FEATURES",
    "LocalMap",
    "Vocabulary",
    "build_local_map",
    "lidar_cell_features",
    "MODALITIES",
    "ElevationMap",
    "FeatureConfig",
    "band_energies",
    "colour_layout",
    "concatenate",
    "elevation_map",
    "extract_frame_features",
    "extract_geometry_features",
    "extract_image_features",
    "extract_imu_features",
    "extract_odometry_features",
    "lbp_codes",
    "lbp_histogram",
    "modality_sizes",
    "resample_linear",
    "slip_ratio",
    "uniform_lut",
]
