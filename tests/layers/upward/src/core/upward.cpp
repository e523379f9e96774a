// Fixture of the layers_catches_upward_include test: core may not include model.
#include "egowam/model/wam.h"
