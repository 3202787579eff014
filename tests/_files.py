"""Files edited as a careful hand would: arrays written back with a fresh checksum (what
`twolink._checkpoint.atomic_savez` stores), so that the checks behind the checksum are the
ones a test meets."""

from twolink._checkpoint import _DIGEST, atomic_savez


def resave(path, arrays: dict):
    """``arrays`` (from a twolink .npz, edited) written to ``path`` with their own checksum."""
    atomic_savez(path, {k: v for k, v in arrays.items() if k != _DIGEST})
    return path
