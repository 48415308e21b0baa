# CL only: the classifier gates BIPs on the raw normalised joints.
name: cl
kind: cl
hidden: 64
latent: false
recon: sum              # unused (no RWAE); kept so model.recon / model.imq_scale override every model
imq_scale: raw
agent_layers: auto      # unused (no RWAE); kept so model.agent_layers overrides every model
input: absolute         # what the networks read of a frame: absolute (thesis) | displacement (x_t - x_0 per agent, causal) | both
