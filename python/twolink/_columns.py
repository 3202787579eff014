"""The columns of a sweep, as `_core.map_points` returns them: one entry per point.

Figures are float64, the counters int64, ``status`` int8 (`twolink.STATUS`), and messages a
``message_code`` (int32) per point into ``messages``, the table of distinct strings."""

FLOATS = ("theta0", "residual", "dx", "dy", "mean_speed", "mean_power", "efficiency", "floquet")
INTS = ("periods", "nfev")
NUMERIC = FLOATS + INTS + ("status",)
#: The columns of a map as stored, messages as one string per point.
COLUMNS = NUMERIC + ("message",)
STATUS_CODES = (0, 1, 2, 3)  # as `twolink.STATUS`
