# Search box of the unknown parameters chi (paper 000 eq. 26): names[k] in [lower[k], upper[k]].
# Costates are in canonical units, x6_0_rad in radians, tf_s in seconds.
string[] names
float64[] lower
float64[] upper
