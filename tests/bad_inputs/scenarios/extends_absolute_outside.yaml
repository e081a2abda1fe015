# extends a file outside every allowed folder
# expect: extends: expected a path inside the scenario's folder
# expect: TAMP_TETHER_PATH
# expect: /etc/hostname
extends: /etc/hostname
