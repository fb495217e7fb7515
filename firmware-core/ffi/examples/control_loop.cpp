// How a C++ control loop calls the core: a ros2_control-style hardware
// component's update() (or a libbarrett system's operate()) that ticks the
// primitive every 2 ms and hands its desired position, velocity and
// acceleration to the joint controller, with the vision measurement as the
// coupled variable when there is one. Built and run in the test command, so
// the README's excerpt of it stays true.
//
//   control_loop IMAGE   (runs one movement open loop, prints the final command)
#include <array>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "mpcore.h"

class PrimitiveController {
 public:
  explicit PrimitiveController(const std::vector<uint8_t>& image)
      : core_(std::make_unique<MpCore>()) {  // value-initialised: zeroed
    check(mp_core_load(core_.get(), image.data(), image.size()), "load");
    check(mp_core_info(core_.get(), &info_), "info");
  }

  // Called by the robot's 500 Hz loop; `seen` is the latest vision sample, if any.
  const std::array<MpDesired, MP_MAX_DOFS>& update(const std::optional<MpObservation>& seen) {
    check(mp_core_tick(core_.get(), seen ? &*seen : nullptr, desired_.data(), desired_.size(),
                       &tick_),
          "tick");
    return desired_;
  }

  void restart() { check(mp_core_reset(core_.get()), "reset"); }
  unsigned dofs() const { return info_.dofs; }
  float phase() const { return tick_.phase; }

 private:
  static void check(MpStatus status, const char* what) {
    if (status != MP_STATUS_OK) {
      throw std::runtime_error(std::string(what) + ": " + mp_status_message(status));
    }
  }

  std::unique_ptr<MpCore> core_;  // 30 KiB: on the heap, not the RT thread's stack
  MpCoreInfo info_{};
  MpTickInfo tick_{};
  std::array<MpDesired, MP_MAX_DOFS> desired_{};
};

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s IMAGE\n", argv[0]);
    return 2;
  }
  std::ifstream file(argv[1], std::ios::binary);
  std::vector<uint8_t> image((std::istreambuf_iterator<char>(file)),
                             std::istreambuf_iterator<char>());
  try {
    PrimitiveController controller(image);
    const std::array<MpDesired, MP_MAX_DOFS>* last = nullptr;
    for (int tick = 0; tick < 750; ++tick) {  // 1.5 s at 2 ms
      last = &controller.update(std::nullopt);
    }
    std::printf("after 750 ticks: phase %.4f, dof 0 at %.4f (%u dofs)\n", controller.phase(),
                (*last)[0].position, controller.dofs());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
