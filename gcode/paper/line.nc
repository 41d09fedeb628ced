%
(contourlab: the paper's straight-line experiment)
(a 200 mm line at 30 degrees to X, at 30 m/min; run it on paper-xy and paper-xy-mismatch)
G21 G90 G17 G94
G0 X0 Y0
G4 P0.5            (settle at the start point)
G1 X173.205080757 Y100 F30000
M2
%
