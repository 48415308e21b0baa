# CL only: the classifier gates BIPs on the raw normalised joints.
name: cl
kind: cl
hidden: 64
latent: false
