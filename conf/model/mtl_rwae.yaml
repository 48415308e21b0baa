# MTL RWAE: one network encodes and classifies; BIPs on the latent space.
name: mtl_rwae
kind: mtl_rwae          # mtl_rwae | rwae_cl | cl
hidden: 64
latent: true            # BIPs work on encoded trajectories
recon: sum              # reconstruction cost per step: sum over DOFs (thesis eq. 2.1) | mean over DOFs
imq_scale: raw          # IMQ constants C: raw (thesis 4.2.1, C in {0.1..10}) | dim (C = 2 D_z c, WAE code)
agent_layers: auto      # agent-specific RWAE input/output layers: auto (when the agents' DOFs differ) | always | never (thesis: shared)
cls_weight: 1.0         # weight of the classification CEL in the loss: 1 = eq. 3.2 (thesis); > 1 tips the balance towards the head
input: absolute         # what the networks read of a frame: absolute (thesis) | displacement (x_t - x_0 per agent, causal) | both
