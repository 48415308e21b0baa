# MTL RWAE: one network encodes and classifies; BIPs on the latent space.
name: mtl_rwae
kind: mtl_rwae          # mtl_rwae | rwae_cl | cl
hidden: 64
latent: true            # BIPs work on encoded trajectories
