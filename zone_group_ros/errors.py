"""Exception classes of zone_group_ros, all in one place."""


class ZoneGroupError(Exception):
    """Base class of every error this package raises on purpose."""


class InvalidBoxError(ZoneGroupError, ValueError):
    """A pedestrian box is not finite or has a non-positive size."""


class DatasetError(ZoneGroupError):
    """A dataset file or folder is missing or malformed."""


class BagError(ZoneGroupError):
    """A bag cannot be read or written."""


class ConfigError(ZoneGroupError, ValueError):
    """A parameter or configuration file value is invalid."""


class ImageDecodeError(ZoneGroupError, ValueError):
    """An image message cannot be decoded: unknown encoding, wrong data length or undecodable bytes."""


class TrackingError(ZoneGroupError, ValueError):
    """The group tracker was given input it cannot use (unknown backend, missing member boxes, bad image)."""


class MissingImageSizeError(ConfigError):
    """A grouping step needs the image size (far-away filter, grid, fixed zone dividers) and none is known."""


class DetectorError(ZoneGroupError):
    """A detector backend cannot be built or run: missing model file or optional dependency, bad weights."""


class GeometryError(ZoneGroupError, ValueError):
    """A camera model cannot be built (zero, NaN or missing intrinsics, bad mounting) or self-calibration failed."""


class BatchError(ZoneGroupError, ValueError):
    """A batch run cannot start: bad ``--set`` sweep, an input pattern that matches nothing, a ``--resume`` over a
    run with other options (a usage error: ``zone-group batch`` exits 2)."""
