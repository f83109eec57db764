#include "tank/drivers/driver.hpp"
