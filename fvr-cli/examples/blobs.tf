# For the built-in phantom (--phantom blobs, values 0 to about 1.5): faint blue halos,
# orange cores.
# value   red   green  blue   opacity
0         0     0      0      0
0.3       0.2   0.4    1.0    0.3
0.8       1.0   0.6    0.1    1.0
