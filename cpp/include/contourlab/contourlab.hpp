#pragma once
/// @file contourlab.hpp
/// Everything an embedder needs: `#include <contourlab/contourlab.hpp>`.

#include "contourlab/axis_model.hpp"
#include "contourlab/block_motion.hpp"
#include "contourlab/contour_estimator.hpp"
#include "contourlab/controller.hpp"
#include "contourlab/cross_coupled_controller.hpp"
#include "contourlab/error.hpp"
#include "contourlab/feedforward_controller.hpp"
#include "contourlab/foot_tracker.hpp"
#include "contourlab/machine.hpp"
#include "contourlab/path.hpp"
#include "contourlab/plant.hpp"
#include "contourlab/rhc_controller.hpp"
#include "contourlab/rhc_cost.hpp"
#include "contourlab/simulation.hpp"
#include "contourlab/types.hpp"
#include "contourlab/version.hpp"
