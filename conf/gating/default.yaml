# Gating unit (thesis Algorithm 1, Section 4.2).
y_threshold: 0.6
delta_threshold: 0.95
