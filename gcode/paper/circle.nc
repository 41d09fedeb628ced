%
(contourlab: the paper's circle experiment)
(a full circle of radius 50 mm about the origin, counter-clockwise, at 30 m/min)
G21 G90 G17 G94
G0 X50 Y0
G4 P0.5            (settle at the start point)
G3 X50 Y0 I-50 J0 F30000
M2
%
