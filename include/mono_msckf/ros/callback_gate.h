// CallbackGate: lets a nodelet's destructor wait until none of its callbacks is still running.
//
// Why: the nodelet manager may destroy a nodelet while one of its worker threads is still inside a
// callback of it. On unload it removes the nodelet's callback queues without waiting for the
// callback in progress, and after ros::shutdown() unsubscribing no longer waits either. Without a
// gate, that callback would go on using members that the destructor is freeing under it.
// ThreadSanitizer showed the fuzz rostest's IMU callbacks racing ~ImageProcessorNodelet.
//
// How: every callback holds a Pass for its whole body and returns at once if it gets none. The
// destructor calls close(): from then on no Pass is handed out, and close() returns only when the
// Passes handed out before have all been released. Both sides go through one std::mutex, so the
// callback's last write happens-before the destructor's reads, and ThreadSanitizer can see it.
// What no gate can cover is a callback that the manager starts after the destructor has returned;
// the manager removes the nodelet's queues before it destroys the nodelet, so none is started then.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <mutex>

namespace mono_msckf {

class CallbackGate {
 public:
  class Pass {
   public:
    Pass(Pass&& other) noexcept : gate_(other.gate_) { other.gate_ = nullptr; }
    Pass(const Pass&) = delete;
    Pass& operator=(const Pass&) = delete;
    Pass& operator=(Pass&&) = delete;
    ~Pass() {
      if (gate_) gate_->leave();
    }
    explicit operator bool() const { return gate_ != nullptr; }

   private:
    friend class CallbackGate;
    explicit Pass(CallbackGate* gate) : gate_(gate) {}
    CallbackGate* gate_;
  };

  CallbackGate() = default;
  CallbackGate(const CallbackGate&) = delete;
  CallbackGate& operator=(const CallbackGate&) = delete;

  // A Pass that tests false once close() has been called: the callback must return without
  // touching the nodelet.
  Pass enter() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_) return Pass(nullptr);
    ++inside_;
    return Pass(this);
  }

  // Refuses new Passes, then waits for the open ones. Idempotent. Never call it while holding a Pass.
  void close() {
    std::unique_lock<std::mutex> lock(mutex_);
    closed_ = true;
    left_.wait(lock, [this] { return inside_ == 0; });
  }

  std::size_t inside() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return inside_;
  }

 private:
  void leave() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (--inside_ == 0 && closed_) left_.notify_all();
  }

  mutable std::mutex mutex_;
  std::condition_variable left_;
  std::size_t inside_ = 0;
  bool closed_ = false;
};

}  // namespace mono_msckf
