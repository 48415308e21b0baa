# The gated BIP library (thesis): one BIP per class, gated by the recogniser (Algorithm 1);
# its settings are the bip group (bip.filter: ekf | enkf | pf, bip.library, ...), unchanged.
name: bip
