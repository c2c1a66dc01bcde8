#pragma once
// Customization <-> model::Customization. An empty sequence is an absent override.
#include <string>

#include "harrier/model/customization.hpp"
#include "harrier/msg/customization.h"

namespace harrier::services {

/// Fills `out` from the message. False with `error` when a sequence has the wrong length
/// (an override is all of its entries or none); the values themselves are checked by
/// model::Validate where they are applied.
bool FromMsg(const msg::Customization& in, model::Customization* out, std::string* error);

/// FromMsg, then model::Validate with the vehicle at (x_m, z_m): empty when `out` may be
/// applied, else the reason.
std::string FromMsgValidated(const msg::Customization& in, double x_m, double z_m,
                             model::Customization* out);

/// The message of `c` (its version; vehicle and header left to the caller). False with
/// `error` when it has more regions than the message carries.
bool ToMsg(const model::Customization& c, msg::Customization* out, std::string* error);

}  // namespace harrier::services
