#include "impostor/device.hpp"

namespace canopy::impostor {

Device::~Device() = default;

}  // namespace canopy::impostor
