# RWAE + CL: a plain RWAE (shared by every segmentation) and a separate classifier.
name: rwae_cl
kind: rwae_cl
hidden: 64
latent: true
