"""recognizer=linear: the baselines' causal logistic regression, streaming step equal to the batch path."""

import numpy as np

from regen_bench.evaluation.baselines import causal_features, fit_linear_classifier, predict_linear
from regen_bench.methods.protocols import Recognizer
from regen_bench.methods.recognizers.linear import LinearPerception, LinearRecognizer


class _Prep:
    def __init__(self, seed=0):
        rng = np.random.default_rng(seed)
        self.observed, self.targets = [], []
        for r in range(12):
            T = int(rng.integers(8, 14))
            k = r % 3
            x = np.cumsum(rng.normal(size=(T, 4)) * 0.1, axis=0) + k
            self.observed.append(x)
            self.targets.append(np.full(T, k))
        self.class_weights = np.ones(3)


def test_streaming_step_equals_batch_and_the_baseline():
    prep = _Prep()
    rec = LinearRecognizer(3, fps=5.0)
    rec.fit(prep, range(9))
    assert isinstance(rec, Recognizer)
    for i in range(9, 12):
        x = prep.observed[i]
        batch = rec.run(x)
        rec.reset()
        stream = np.stack([rec.step(row) for row in x])
        np.testing.assert_allclose(stream, batch, rtol=0, atol=1e-12)
        baseline = predict_linear(fit_linear_classifier(prep.observed[:9], prep.targets[:9], 5.0), x, 5.0, 3)
        np.testing.assert_allclose(batch, baseline, atol=1e-12)
        np.testing.assert_allclose(batch.sum(1), 1.0)


def test_the_step_features_are_the_causal_features():
    x = np.random.default_rng(1).normal(size=(6, 2))
    rec = LinearRecognizer(2, fps=4.0)
    seen = []
    rec._proba = lambda rows: seen.append(rows[0]) or np.zeros((1, 2))  # capture the feature row
    for row in x:
        rec.step(row)
    np.testing.assert_allclose(np.stack(seen), causal_features(x, 4.0), atol=1e-14)


def test_perception_hands_the_raw_frame_to_the_bip_library():
    prep = _Prep()
    rec = LinearRecognizer(3, fps=5.0)
    rec.fit(prep, range(9))
    p = LinearPerception(rec)
    rep, probs = p.run(prep.observed[10])
    np.testing.assert_array_equal(rep, prep.observed[10])
    assert probs.shape == (len(prep.observed[10]), 3)
