"""The streaming layer's exact chunked statistics (saropt.streaming.stats): both order-statistic
strategies (radix selection over a re-readable source, tails of a one-pass stream) share
numpy's rank and interpolation arithmetic and equal np.quantile / np.percentile bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.streaming import stats as S
from saropt.streaming.readers import ArrayValues

QS = (0.0, 0.001, 0.25, 0.5, 0.75, 0.999, 1.0)


@pytest.mark.parametrize("n", [1, 2, 7, 1000, 4097])
def test_linear_ranks_give_numpys_quantiles(n):
    v = np.sort(np.random.default_rng(n).exponential(3.0, n))
    prev, nxt, gamma = S.linear_ranks(n, np.asarray(QS))
    got = S._lerp(v[prev], v[nxt], gamma)
    np.testing.assert_array_equal(got, np.quantile(v, QS))


@pytest.mark.parametrize("n, chunk", [(1, 1), (1000, 128), (5000, 999)])
def test_radix_quantiles_and_tail_percentiles_equal_numpy(n, chunk):
    v = np.random.default_rng(7).exponential(3.0, n)
    assert S.quantiles(ArrayValues(v), QS, chunk) == [float(x) for x in np.quantile(v, QS)]
    tails = S.TailPercentiles(n, (0.1, 99.9))
    for s in range(0, n, chunk):
        tails.push(v[s:s + chunk])
    np.testing.assert_array_equal(tails.result(), np.percentile(v, (0.1, 99.9)))
