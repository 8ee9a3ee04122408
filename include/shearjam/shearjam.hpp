// Umbrella header: every policy, the hosts, the protocol, observables, I/O and the named variants.
#pragma once

#include <shearjam/common_variants.hpp>
#include <shearjam/io/checkpoint.hpp>
#include <shearjam/io/scene.hpp>
#include <shearjam/io/xyz.hpp>
#include <shearjam/observables/observables.hpp>
#include <shearjam/protocol/placement.hpp>
#include <shearjam/protocol/reversal_protocol.hpp>
