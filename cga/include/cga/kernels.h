// All Gaalop-generated kernels (cga/kernels/*.h). Written by tools/regen_kernels.py.
#pragma once

#include "cga/kernels/apply_motor_to_point.h"
#include "cga/kernels/compose_motors.h"
#include "cga/kernels/line_through_points.h"
#include "cga/kernels/motor_exp.h"
#include "cga/kernels/motor_log.h"
#include "cga/kernels/motor_on_twist.h"
#include "cga/kernels/motor_on_wrench.h"
#include "cga/kernels/plane_point_distance.h"
#include "cga/kernels/point_from_coordinates.h"
#include "cga/kernels/point_sphere_inner.h"
#include "cga/kernels/screw_location.h"
#include "cga/kernels/sphere_sphere_inner.h"
#include "cga/kernels/twist_from_vectors.h"
#include "cga/kernels/wrench_from_vectors.h"
