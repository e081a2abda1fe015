# extends climbs out of the tree
# expect: extends: expected a path inside
# expect: TAMP_TETHER_PATH
extends: ../../../../../../../../../../etc/hostname
