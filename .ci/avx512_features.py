"""Print this machine's AVX-512 dispatch targets of numpy, space-separated, for
NPY_DISABLE_CPU_FEATURES (nothing when the CPU has none): .ci/run runs the numerics tests once more
with them disabled, as on a CPU without AVX-512."""
try:
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
except ImportError:   # numpy < 2
    from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__

print(" ".join(f for f in __cpu_dispatch__
               if (f == "X86_V4" or f.startswith("AVX512")) and __cpu_features__.get(f)))
