%
(contourlab example: a three-axis helix, for mill-xyz or any machine with X, Y and Z)
(three counter-clockwise turns of radius 20 mm about X0 Y0, rising 15 mm, at 6 m/min,)
(entered and left along radial straight moves, so that two 90 degree corners are part of it)
G21 G90 G17 G94
G0 Z5
G0 X30 Y0
G0 Z0
G4 P0.2                          (settle on the start point)
G1 X20 Y0 Z0 F6000               (radial lead-in)
G3 X20 Y0 Z15 I-20 J0 P3         (three turns, 5 mm pitch)
G1 X30 Y0 Z15                    (radial lead-out)
G0 Z25
M2
%
