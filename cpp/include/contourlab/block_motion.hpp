#pragma once
/// @file block_motion.hpp
/// The kinds of program block, written once: the Python front end stores them in
/// Program.motion (contourlab.program reads them from here) and the path is built from them.

#include <cstdint>

namespace contourlab {

enum class BlockMotion : std::int8_t {
    rapid = 0,    ///< G0 straight line at the machine's rapid rate
    line = 1,     ///< G1 straight line at the programmed feed
    arc_cw = 2,   ///< G2 clockwise (helical) arc about the plane normal
    arc_ccw = 3,  ///< G3 counter-clockwise (helical) arc
    dwell = 4,    ///< G4: zero length, holds for its time
    stop = 5,     ///< M0/M1 program stop: zero length, the speed goes to zero
};

}  // namespace contourlab
