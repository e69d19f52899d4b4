#pragma once
// ConfigError and the value checks now live with the rest of the typed error family in
// cdhd/common/errors.hpp; this header is kept so that existing includes still work.

#include "cdhd/common/errors.hpp"
