# Linear: the causal logistic regression of the baselines stage (regen_bench/methods/recognizers/linear.py)
# as the recogniser; the BIP library works on the raw normalised joints (as CL); no network, no search.
# Named logreg (cells logreg-<seg>): the report's "linear" rows are the Table 4.3 baseline.
name: logreg
kind: linear
