// SPDX-License-Identifier: BSD-3-Clause
#include "spherecal/types.h"

#include "spherecal/error.h"

namespace spherecal {

const char* version() { return SPHERECAL_VERSION; }

std::string toString(Setup setup) {
  return setup == Setup::EyeToHand ? "eye-to-hand" : "eye-in-hand";
}

std::string toString(Role role) { return role == Role::Calibrate ? "calibrate" : "verify"; }

std::string sideToString(Side side) {
  if (side == Side::Plus) return "+y";
  if (side == Side::Minus) return "-y";
  return "auto";
}

double sign(Side side) {
  if (side == Side::Plus) return +1.0;
  if (side == Side::Minus) return -1.0;
  throw std::logic_error("spherecal internal error: sign of side " + std::to_string(static_cast<int>(side)) +
                         " (only Side::Plus and Side::Minus have one)");
}

Setup parseSetup(const std::string& text, const std::string& what) {
  if (text == "eye-to-hand") return Setup::EyeToHand;
  if (text == "eye-in-hand") return Setup::EyeInHand;
  throw InvalidInput(what + ": unknown setup " + quoteInput(text) + ", expected eye-to-hand or eye-in-hand");
}

Role parseRole(const std::string& text, const std::string& what) {
  if (text == "calibrate") return Role::Calibrate;
  if (text == "verify") return Role::Verify;
  throw InvalidInput(what + ": unknown role " + quoteInput(text) + ", expected calibrate or verify");
}

Side parseSide(const std::string& text, const std::string& what, bool allow_auto) {
  if (text == "+y") return Side::Plus;
  if (text == "-y") return Side::Minus;
  if (allow_auto && text == "auto") return kSideAuto;
  throw InvalidInput(what + ": unknown side " + quoteInput(text) + ", expected +y, -y" +
                     (allow_auto ? " or auto" : ""));
}

}  // namespace spherecal
