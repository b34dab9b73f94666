"""Small 3-vector helpers: ``np.cross`` costs ~20 us per call on 3-vectors, these ~1 us."""
import numpy as np


def cross(a, b):
    """a x b for 3-vectors (plain floats arithmetic, returns a new array)."""
    return np.array((a[1] * b[2] - a[2] * b[1],
                     a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]))


def skew(a):
    """The matrix [a]x with skew(a) @ b == cross(a, b) (thesis Appendix B, eq B.3)."""
    return np.array(((0.0, -a[2], a[1]), (a[2], 0.0, -a[0]), (-a[1], a[0], 0.0)))
