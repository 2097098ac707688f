# Transfer function for CT in Hounsfield units (e.g. ../shared/data/ct_head.nrrd):
# air black, soft tissue a faint warm red, bone ivory to white.
#
# One control point per line: value red green blue opacity ('#' starts a comment).
# Values increase strictly; colour and opacity are >= 0. Between points everything is
# interpolated linearly, beyond the ends it is constant. The emission rendered per channel
# is colour x opacity (premultiplied), per voxel.
#
# value   red    green  blue   opacity
-1024     0      0      0      0
-300      0      0      0      0
-50       1.0    0.45   0.3    0.015
100       1.0    0.5    0.35   0.02
250       1.0    0.85   0.7    0.08
700       1.0    0.95   0.85   0.5
2000      1.0    1.0    1.0    1.0
