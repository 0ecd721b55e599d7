"""The OpenBLAS controls of design/blas.py on the OpenBLAS numpy loads (every wheel of the
project's dependencies bundles one)."""

import numpy as np

from design.blas import blas_core, blas_threads, blas_threads_set, single_threaded_blas


def test_thread_count_is_set_inside_the_block_and_restored_after():
    before = blas_threads()
    assert before is not None and before >= 1
    with single_threaded_blas():
        assert blas_threads() == 1
        # the results inside are ordinary numbers: a product checked against its definition
        a = np.arange(12.0).reshape(3, 4)
        np.testing.assert_array_equal(a @ a.T, [[14, 38, 62], [38, 126, 214], [62, 214, 366]])
    assert blas_threads() == before
    with blas_threads_set(None):
        assert blas_threads() == before


def test_kernel_family_is_named():
    # DYNAMIC_ARCH OpenBLAS names the kernels it chose for this CPU (Haswell, SkylakeX, Zen, ...)
    core = blas_core()
    assert isinstance(core, str) and core.isprintable() and 0 < len(core) < 40
