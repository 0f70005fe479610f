"""The one truncated SVD of the formulations (stc/rank.py) on a matrix LAPACK's divide-and-conquer
driver does not converge on."""

from pathlib import Path

import numpy as np
import pytest

from stc.rank import truncated_svd

#: a working-set level of inequality draw 489 (profile deficient_linked, rtol = 1e-2): numpy's
#: gesdd (OpenBLAS 0.3.31) raised "SVD did not converge" on it; singular values 1 ... 2e-16
M = np.load(Path(__file__).parent / "data" / "gesdd_nonconvergent_27x39.npy")


def test_truncated_svd_answers_where_gesdd_does_not_converge():
    for full in (False, True):
        svd = truncated_svd(M, 0.0, np.linalg.norm(M), full=full)
        # the kept part is M up to the dropped singular values (noise floor 1e-9 ||M||)
        dropped = svd.s_all[svd.rank :]
        assert (
            np.linalg.norm(svd.U @ np.diag(svd.s) @ svd.Vt - M, 2)
            <= max(dropped, default=0) + 1e-13
        )
        assert np.allclose(svd.Vt @ svd.Vt.T, np.eye(svd.rank), atol=1e-13)
        assert np.all(np.diff(svd.s_all) <= 0)
        if full:  # the complement completes an orthonormal basis of the columns' space
            B = np.vstack([svd.Vt, svd.Vt_null])
            assert np.allclose(B @ B.T, np.eye(M.shape[1]), atol=1e-12)


def test_a_non_finite_matrix_keeps_numpys_error():
    # the resolvers catch LinAlgError and report the solve as failed (tests/faults)
    bad = M.copy()
    bad[3, 5] = np.nan
    with pytest.raises(np.linalg.LinAlgError):
        truncated_svd(bad, 0.0, 1.0)
