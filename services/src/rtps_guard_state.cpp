// The RTPS guard's memory across datagrams (rtps_guard.hpp): per writer its highest
// sequence number, per participant its announcement.
#include <algorithm>
#include <iterator>

#include "harrier/services/rtps_guard.hpp"
#include "rtps_guard_payload.hpp"

namespace harrier::services {
namespace {

template <std::size_t N>
std::size_t Fnv(const std::array<uint8_t, N>& bytes) {
  return static_cast<std::size_t>(guard_detail::Fnv1a(bytes.data(), N));
}

// Room for one more record: those unseen for `forget` go once the map is full; false
// when it is still full (a flood of senders: the new one is left untracked).
template <typename Map, typename Time, typename Duration>
bool MakeRoom(Map* records, std::size_t capacity, Time now, Duration forget) {
  if (records->size() < capacity) return true;
  for (auto r = records->begin(); r != records->end();) {
    r = now - r->second.seen > forget ? records->erase(r) : std::next(r);
  }
  return records->size() < capacity;
}

}  // namespace

std::size_t SequenceWindow::Hash::operator()(const Key& key) const { return Fnv(key); }

namespace {
SequenceWindow::Key KeyOf(const SequenceClaim& c) {
  SequenceWindow::Key key{};
  std::copy(c.writer.begin(), c.writer.end(), key.begin());
  key[16] = static_cast<uint8_t>(c.kind);
  return key;
}
}  // namespace

bool SequenceWindow::Admit(const std::vector<SequenceClaim>& claims, Clock::time_point now) {
  if (claims.empty()) return true;
  std::lock_guard<std::mutex> lock(mutex_);
  for (const SequenceClaim& c : claims) {
    const auto it = records_.find(KeyOf(c));
    if (it == records_.end()) continue;
    const double age_s = std::max(0.0, std::chrono::duration<double>(now - it->second.seen).count());
    // In double: an age of years must not overflow the bound.
    const double bound = static_cast<double>(it->second.highest) + kSlack + kTopRateHz * age_s;
    if (static_cast<double>(c.sequence) > bound) return false;
  }
  for (const SequenceClaim& c : claims) {
    const Key key = KeyOf(c);
    auto it = records_.find(key);
    if (it == records_.end()) {
      if (!MakeRoom(&records_, kMaxWriters, now, kForget)) continue;
      it = records_.emplace(key, Record{c.sequence, now}).first;
    }
    it->second.highest = std::max(it->second.highest, c.sequence);
    it->second.seen = now;
  }
  return true;
}

std::size_t SequenceWindow::writers() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return records_.size();
}

std::size_t AnnouncementPins::Hash::operator()(const GuidPrefix& prefix) const { return Fnv(prefix); }

bool AnnouncementPins::Admit(const std::vector<Announcement>& announcements, Clock::time_point now) {
  if (announcements.empty()) return true;
  std::lock_guard<std::mutex> lock(mutex_);
  for (const Announcement& a : announcements) {
    const auto it = pins_.find(a.participant);
    // A pin unseen for kForget goes: what it pinned, if anything, has not been heard since.
    if (it != pins_.end() && it->second.digest != a.digest && now - it->second.seen <= kForget) {
      return false;
    }
  }
  for (const Announcement& a : announcements) {
    auto it = pins_.find(a.participant);
    if (it == pins_.end()) {
      if (!MakeRoom(&pins_, kMaxParticipants, now, kForget)) continue;
      it = pins_.emplace(a.participant, Pin{a.digest, now}).first;
    }
    it->second.digest = a.digest;
    it->second.seen = now;
  }
  return true;
}

std::size_t AnnouncementPins::participants() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return pins_.size();
}

}  // namespace harrier::services
