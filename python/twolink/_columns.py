"""The columns of a sweep, as `_core.map_points` returns them: one entry per point.

Figures are float64 (NaN where the cycle was not found), the counters int64, ``status`` and
``integrator`` int8 (`twolink.STATUS`; 0 = dopri5, 1 = collocation), and messages a
``message_code`` (int32) per point into ``messages``, the table of distinct strings."""

FLOATS = ("theta0", "residual", "dx", "dy", "mean_speed", "mean_power", "efficiency", "floquet",
          "floquet_exponent")
INTS = ("periods", "nfev")
CODES = ("status", "integrator")  # int8 each
NUMERIC = FLOATS + INTS + CODES
#: The columns of a map as stored, messages as one string per point.
COLUMNS = NUMERIC + ("message",)
STATUS_CODES = (0, 1, 2, 3)  # as `twolink.STATUS`
INTEGRATORS = ("dopri5", "collocation")  # the ``integrator`` codes 0 and 1
