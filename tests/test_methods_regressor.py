"""generator=regressor: causal (step t ignores later frames), streaming equals batch, it learns, it saves."""

import numpy as np
import pytest
import torch

from regen_bench.methods.generators.regressor import RecurrentRegressor, RegressorGenerator, regression_set
from regen_bench.methods.protocols import Generator, run_steps
from regen_bench.nets import NetParams, TrainConfig, load_model, save_model


class _Prep:
    """Observed (T, 3) sinusoids; the controlled agent (T, 2) a lagged, mixed copy of them."""

    def __init__(self, n=24, seed=0):
        rng = np.random.default_rng(seed)
        self.observed, self.controlled = [], []
        for _ in range(n):
            T = int(rng.integers(15, 25))
            t = np.arange(T)[:, None] / 4.0
            x = np.sin(t + rng.uniform(0, 6, size=(1, 3)))
            lag = np.vstack([x[:1], x[:-1]])
            self.observed.append(x)
            self.controlled.append(np.hstack([lag[:, :1] + lag[:, 1:2], -lag[:, 2:]]))


def _model(seed=0):
    torch.manual_seed(seed)
    return RecurrentRegressor(3, 2, hidden=8, dropout=0.1).eval()


def test_output_at_step_t_does_not_change_when_future_frames_change():
    model = _model()
    x = np.random.default_rng(1).normal(size=(12, 3))
    y = model.predict(x)
    x2 = x.copy()
    x2[7:] = np.random.default_rng(2).normal(size=(5, 3)) * 10
    y2 = model.predict(x2)
    np.testing.assert_array_equal(y[:7], y2[:7])
    assert not np.allclose(y[7:], y2[7:])


def test_streaming_step_equals_the_batch_pass():
    gen = RegressorGenerator(_model())
    assert isinstance(gen, Generator)
    x = np.random.default_rng(3).normal(size=(10, 3))
    probs = np.full((10, 2), 0.5)
    batch, prims, phases = gen.run(x, probs, np.zeros(2))
    stream, sprims, sphases = run_steps(gen, x, probs, np.zeros(2))
    np.testing.assert_allclose(stream, batch, atol=1e-6)
    assert np.all(prims == 0) and np.all(sprims == 0) and np.isnan(phases).all() and np.isnan(sphases).all()


def test_fit_learns_the_lagged_map_better_than_holding_still():
    prep = _Prep()
    gen = RegressorGenerator(params=NetParams(lr=1e-2, dropout=0.0, hidden=16), cfg=TrainConfig(epochs=60, batch_size=8))
    gen.fit(prep, range(20))
    test = range(20, 24)
    mse = np.mean([np.mean((gen.run(prep.observed[i], None, None)[0] - prep.controlled[i]) ** 2) for i in test])
    hold = np.mean([np.mean((prep.controlled[i] - prep.controlled[i][0]) ** 2) for i in test])
    assert mse < 0.5 * hold, (mse, hold)


def test_the_training_set_holds_both_agents_and_the_model_round_trips(tmp_path):
    prep = _Prep(4)
    s = regression_set(prep, [0, 1])
    assert s.n_dofs == 5 and s.targets is None
    model = _model()
    save_model(model, tmp_path / "m.pt")
    again = load_model(tmp_path / "m.pt")
    x = prep.observed[0]
    np.testing.assert_array_equal(again.predict(x), model.predict(x))
    terms, _ = model.compute_loss_tm(torch.from_numpy(s.x).transpose(0, 1), torch.from_numpy(s.mask).T)
    assert float(terms["loss"].detach()) == pytest.approx(
        np.mean(np.concatenate([((model.predict(prep.observed[i]) - prep.controlled[i]) ** 2).mean(1)
                                for i in (0, 1)])), rel=1e-5)


def test_a_saved_regressor_loads_in_a_process_that_never_imported_it(tmp_path):
    """A resumed sweep loads the cached regressor before anything imports its module."""
    import subprocess
    import sys

    from regen_bench.methods.generators.regressor import RecurrentRegressor
    from regen_bench.nets.io import save_model

    save_model(RecurrentRegressor(3, 2, hidden=4), tmp_path / "model_s0.pt")
    code = ("import sys; from regen_bench.nets.io import load_model; "
            "assert 'regen_bench.methods.generators.regressor' not in sys.modules; "
            f"m = load_model({str(tmp_path / 'model_s0.pt')!r}); print(type(m).__name__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "RecurrentRegressor", out.stderr[-2000:]
