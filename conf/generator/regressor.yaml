# A learned generator without gating or primitives: a causal LSTM (model.hidden units, as CL) from the
# observed agent's frames so far to the controlled agent's current frame; one model for all interactions;
# searched like the networks (tuning.space lr and dropout, profile trials/folds/epochs, refit seeds).
# regen_bench/methods/generators/regressor.py
name: regressor
