#pragma once
// A thin RAII layer over the Cyclone DDS 0.10 C API (there is no packaged C++ binding).
// Each entity is deleted in its destructor; every return code is checked and a failure
// throws DdsError with the operation and dds_strretcode. Topics are fixed-size idlc types,
// so write() and take_newest() copy into caller memory and never allocate.
#include <dds/dds.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "sdtk/model/error.h"

namespace sdtk::runtime {

/// A DDS call that failed; the message names the call and the return code's text.
class DdsError : public Error {
 public:
  using Error::Error;
};

/// Returns rc when it is not negative; throws DdsError("<what>: <dds_strretcode>") otherwise.
dds_return_t check(dds_return_t rc, const char* what);

/// Owns one DDS entity handle (move-only); dds_delete in the destructor deletes its children.
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t handle) : handle_(handle) {}
  Entity(Entity&& other) noexcept : handle_(other.handle_) { other.handle_ = 0; }
  Entity& operator=(Entity&& other) noexcept;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  ~Entity();

  dds_entity_t handle() const { return handle_; }

 private:
  dds_entity_t handle_ = 0;
};

/// QoS of the sdtk topics. Reliable KEEP_LAST(1) by default: a late sample is replaced by a
/// newer one instead of queueing, which is what a control loop wants.
struct QosSettings {
  bool reliable = true;
  int history_depth = 1;           ///< KEEP_LAST depth, >= 1
  double max_blocking_s = 0.01;    ///< reliable writers block at most this long, s
  std::string partition = "sdtk";  ///< empty: the default partition
};

/// A domain participant. With a non-empty cyclone_config (a Cyclone XML configuration
/// string), the domain is first created from it (dds_create_domain), overriding
/// CYCLONEDDS_URI for this process; otherwise CYCLONEDDS_URI applies as usual.
/// With receive_fifo_priority > 0, Cyclone receives on one thread ("recv") at that SCHED_FIFO
/// priority (merged into the configuration), for listeners that run a control step; when the
/// process may not use SCHED_FIFO (asked first: Cyclone aborts on a refused thread), the
/// domain is made without it and warning() says so.
class Participant {
 public:
  explicit Participant(dds_domainid_t domain, const std::string& cyclone_config = "", int receive_fifo_priority = 0);
  dds_entity_t handle() const { return participant_.handle(); }
  const std::string& warning() const { return warning_; }

 private:
  std::string warning_;
  Entity domain_;  // declared first so that it is deleted last
  Entity participant_;
};

/// A topic of the idlc-generated type described by `descriptor`.
class Topic {
 public:
  Topic(const Participant& participant, const dds_topic_descriptor_t* descriptor, const std::string& name);
  dds_entity_t handle() const { return topic_.handle(); }

 private:
  Entity topic_;
};

/// A data writer on its own publisher (which carries the partition).
class Writer {
 public:
  Writer(const Participant& participant, const Topic& topic, const QosSettings& qos);
  /// Publishes one sample of the topic's type. Throws DdsError.
  void write(const void* sample) const;
  /// Number of readers currently matched.
  int matched_readers() const;
  dds_entity_t handle() const { return writer_.handle(); }

 private:
  Entity publisher_;
  Entity writer_;
};

/// A data reader on its own subscriber (which carries the partition).
class Reader {
 public:
  /// With `on_data`, a data-available listener calls it in Cyclone's receive thread as each
  /// sample arrives (no hand-over to another thread: the lowest latency, as ddsperf's
  /// default); it must take the data and must not throw (an exception ends the process).
  /// Deleting the reader waits for a running call to return.
  Reader(const Participant& participant, const Topic& topic, const QosSettings& qos,
         std::function<void()> on_data = {});
  /// Takes every available sample; the newest one with valid data is copied to `sample`
  /// (of the topic's type T) and its info to `info` if given. Returns how many valid
  /// samples were taken (0: none, and `sample` is untouched).
  template <class T>
  int take_newest(T& sample, dds_sample_info_t* info = nullptr) const {
    return take_newest_if(
        sample, [](const T&, const dds_sample_info_t&) { return true; }, info);
  }
  /// As take_newest, but only the valid samples for which accept(sample, info) is true count
  /// (it sees each one, in arrival order): the newest accepted one is copied.
  template <class T, class Accept>
  int take_newest_if(T& sample, Accept&& accept, dds_sample_info_t* info = nullptr) const {
    T scratch;
    dds_sample_info_t si;
    int taken = 0;
    while (take_one(&scratch, &si)) {
      if (!si.valid_data || !accept(scratch, si)) continue;  // invalid: e.g. the writer went away
      sample = scratch;
      if (info) *info = si;
      ++taken;
    }
    return taken;
  }
  /// Number of writers currently matched.
  int matched_writers() const;
  dds_entity_t handle() const { return reader_.handle(); }

 private:
  /// dds_take of at most one sample into `sample`; true when one was taken.
  bool take_one(void* sample, dds_sample_info_t* info) const;

  std::unique_ptr<std::function<void()>> on_data_;  // a stable address for the listener
  Entity subscriber_;
  Entity reader_;  // declared last: deleted first, before on_data_ goes
};

/// A wait set triggered when data arrives on any attached reader.
class WaitSet {
 public:
  explicit WaitSet(const Participant& participant);
  /// Attaches a read condition for any unread sample of `reader`.
  void attach(const Reader& reader);
  /// Blocks until data arrives or `timeout` passes; true when data arrived.
  bool wait(std::chrono::nanoseconds timeout) const;

 private:
  Entity waitset_;
  std::vector<Entity> conditions_;
};

/// Polls until `writer` has a matched reader and `reader` a matched writer (true), `stop`
/// is set or `timeout` passes (false).
bool wait_for_match(const Writer& writer, const Reader& reader, std::chrono::nanoseconds timeout,
                    const std::atomic<bool>& stop);

}  // namespace sdtk::runtime
