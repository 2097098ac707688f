# A grey transfer function for CT (Hounsfield units): soft tissue and bone, no air.
# All three channels are equal, so fvr prepares one spectrum and writes grey RGB.
# value   red  green  blue  opacity
-1024     1    1      1     0
-200      1    1      1     0
2000      1    1      1     1
