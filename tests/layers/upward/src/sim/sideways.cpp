// Fixture of the layers_catches_upward_include test: sim and policy share a level.
#include "egowam/policy/policy.h"
