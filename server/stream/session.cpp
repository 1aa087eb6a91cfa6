#include "stream/session.hpp"

#include <algorithm>
#include <chrono>

namespace canopy::stream {

std::int64_t now_us() {
  static const auto start = std::chrono::steady_clock::now();
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - start).count();
}

void Hub::add(std::shared_ptr<Session> s) {
  {
    std::lock_guard lock(mu_);
    sessions_.push_back(std::move(s));
    ++pokes_;
  }
  cv_.notify_all();
}

void Hub::remove(std::uint64_t id) {
  std::shared_ptr<Session> gone;
  {
    std::lock_guard lock(mu_);
    auto it = std::find_if(sessions_.begin(), sessions_.end(), [&](const auto& s) { return s->id == id; });
    if (it == sessions_.end()) return;
    gone = *it;
    sessions_.erase(it);
    ++pokes_;
  }
  {
    std::lock_guard lock(gone->mu);
    gone->closed = true;
    gone->outbox.reset();
  }
  cv_.notify_all();
}

std::vector<std::shared_ptr<Session>> Hub::snapshot() const {
  std::lock_guard lock(mu_);
  return sessions_;
}

std::size_t Hub::size() const {
  std::lock_guard lock(mu_);
  return sessions_.size();
}

void Hub::notify_render() {
  {
    std::lock_guard lock(mu_);
    ++pokes_;
  }
  cv_.notify_all();
}

void Hub::wait_render(std::int64_t deadline_us, std::uint64_t& seen) {
  std::unique_lock lock(mu_);
  const std::int64_t wait = std::max<std::int64_t>(0, deadline_us - now_us());
  cv_.wait_for(lock, std::chrono::microseconds(wait), [&] { return pokes_ != seen; });
  seen = pokes_;
}

void Hub::set_wake(std::function<void()> wake) {
  std::lock_guard lock(mu_);
  wake_ = std::move(wake);
}

void Hub::post_writable(std::uint64_t id) {
  std::function<void()> wake;
  {
    std::lock_guard lock(mu_);
    if (std::find(writable_.begin(), writable_.end(), id) == writable_.end()) writable_.push_back(id);
    wake = wake_;
  }
  if (wake) wake();
}

std::vector<std::uint64_t> Hub::take_writable() {
  std::lock_guard lock(mu_);
  std::vector<std::uint64_t> out;
  out.swap(writable_);
  return out;
}

}  // namespace canopy::stream
