#include "sdtk/runtime/dds.h"

#include <fmt/format.h>

#include <cstdlib>
#include <memory>
#include <thread>

#include "sdtk/runtime/realtime.h"

namespace sdtk::runtime {

namespace {

struct QosDeleter {
  void operator()(dds_qos_t* q) const { dds_delete_qos(q); }
};
using QosPtr = std::unique_ptr<dds_qos_t, QosDeleter>;

QosPtr partition_qos(const QosSettings& s) {
  QosPtr q(dds_create_qos());
  if (!s.partition.empty()) dds_qset_partition1(q.get(), s.partition.c_str());
  return q;
}

QosPtr endpoint_qos(const QosSettings& s) {
  if (s.history_depth < 1)
    throw InputError(fmt::format("DDS QoS: history depth {} must be at least 1", s.history_depth));
  QosPtr q(dds_create_qos());
  dds_qset_reliability(q.get(), s.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       DDS_SECS(s.max_blocking_s));
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, s.history_depth);
  dds_qset_durability(q.get(), DDS_DURABILITY_VOLATILE);
  return q;
}

}  // namespace

dds_return_t check(dds_return_t rc, const char* what) {
  if (rc < 0) throw DdsError(fmt::format("{}: {}", what, dds_strretcode(rc)));
  return rc;
}

Entity& Entity::operator=(Entity&& other) noexcept {
  if (this != &other) {
    if (handle_ > 0) dds_delete(handle_);
    handle_ = other.handle_;
    other.handle_ = 0;
  }
  return *this;
}

Entity::~Entity() {
  if (handle_ > 0) dds_delete(handle_);
}

Participant::Participant(dds_domainid_t domain, const std::string& cyclone_config, int receive_fifo_priority) {
  if (receive_fifo_priority > 0 && !fifo_thread_permitted(receive_fifo_priority)) {
    // Cyclone aborts when it cannot create a configured thread, so ask first.
    warning_ = fmt::format(
        "Cyclone's receive thread may not have SCHED_FIFO priority {}; it runs with the default "
        "policy",
        receive_fifo_priority);
    receive_fifo_priority = 0;
  }
  if (receive_fifo_priority > 0) {
    // Cyclone merges a comma-separated list of configurations; by default it has a second
    // receive thread ("recvUC") that the Threads element cannot name, hence one thread.
    const char* env = std::getenv("CYCLONEDDS_URI");
    const std::string base = !cyclone_config.empty() ? cyclone_config : env ? env : "";
    const std::string fragment = fmt::format(
        "<CycloneDDS><Domain id=\"any\"><Internal><MultipleReceiveThreads>false</MultipleReceiveThreads></Internal>"
        "<Threads><Thread name=\"recv\"><Scheduling><Class>realtime</Class><Priority>{}</Priority></Scheduling>"
        "</Thread></Threads></Domain></CycloneDDS>",
        receive_fifo_priority);
    const std::string merged = base.empty() ? fragment : base + "," + fragment;
    domain_ = Entity(check(dds_create_domain(domain, merged.c_str()), "dds_create_domain"));
  } else if (!cyclone_config.empty()) {
    domain_ = Entity(check(dds_create_domain(domain, cyclone_config.c_str()), "dds_create_domain"));
  }
  participant_ = Entity(check(dds_create_participant(domain, nullptr, nullptr), "dds_create_participant"));
}

Topic::Topic(const Participant& participant, const dds_topic_descriptor_t* descriptor, const std::string& name)
    : topic_(check(dds_create_topic(participant.handle(), descriptor, name.c_str(), nullptr, nullptr),
                   "dds_create_topic")) {}

Writer::Writer(const Participant& participant, const Topic& topic, const QosSettings& qos) {
  publisher_ = Entity(
      check(dds_create_publisher(participant.handle(), partition_qos(qos).get(), nullptr), "dds_create_publisher"));
  writer_ = Entity(check(dds_create_writer(publisher_.handle(), topic.handle(), endpoint_qos(qos).get(), nullptr),
                         "dds_create_writer"));
}

void Writer::write(const void* sample) const { check(dds_write(writer_.handle(), sample), "dds_write"); }

int Writer::matched_readers() const {
  dds_publication_matched_status_t st;
  check(dds_get_publication_matched_status(writer_.handle(), &st), "dds_get_publication_matched_status");
  return static_cast<int>(st.current_count);
}

Reader::Reader(const Participant& participant, const Topic& topic, const QosSettings& qos,
               std::function<void()> on_data) {
  subscriber_ = Entity(
      check(dds_create_subscriber(participant.handle(), partition_qos(qos).get(), nullptr), "dds_create_subscriber"));
  std::unique_ptr<dds_listener_t, decltype(&dds_delete_listener)> listener(nullptr, &dds_delete_listener);
  if (on_data) {
    on_data_ = std::make_unique<std::function<void()>>(std::move(on_data));
    listener.reset(dds_create_listener(on_data_.get()));
    if (!listener) throw DdsError("dds_create_listener: out of memory");
    dds_lset_data_available(listener.get(),
                            [](dds_entity_t, void* arg) noexcept { (*static_cast<std::function<void()>*>(arg))(); });
  }
  reader_ =
      Entity(check(dds_create_reader(subscriber_.handle(), topic.handle(), endpoint_qos(qos).get(), listener.get()),
                   "dds_create_reader"));
}

bool Reader::take_one(void* sample, dds_sample_info_t* info) const {
  void* buffers[1] = {sample};
  return check(dds_take(reader_.handle(), buffers, info, 1, 1), "dds_take") > 0;
}

int Reader::matched_writers() const {
  dds_subscription_matched_status_t st;
  check(dds_get_subscription_matched_status(reader_.handle(), &st), "dds_get_subscription_matched_status");
  return static_cast<int>(st.current_count);
}

WaitSet::WaitSet(const Participant& participant)
    : waitset_(check(dds_create_waitset(participant.handle()), "dds_create_waitset")) {}

void WaitSet::attach(const Reader& reader) {
  Entity condition(
      check(dds_create_readcondition(reader.handle(), DDS_NOT_READ_SAMPLE_STATE), "dds_create_readcondition"));
  check(dds_waitset_attach(waitset_.handle(), condition.handle(), condition.handle()), "dds_waitset_attach");
  conditions_.push_back(std::move(condition));
}

bool WaitSet::wait(std::chrono::nanoseconds timeout) const {
  const dds_duration_t t = timeout.count() > 0 ? timeout.count() : 0;
  return check(dds_waitset_wait(waitset_.handle(), nullptr, 0, t), "dds_waitset_wait") > 0;
}

bool wait_for_match(const Writer& writer, const Reader& reader, std::chrono::nanoseconds timeout,
                    const std::atomic<bool>& stop) {
  const auto give_up = std::chrono::steady_clock::now() + timeout;
  while (writer.matched_readers() == 0 || reader.matched_writers() == 0) {
    if (stop.load() || std::chrono::steady_clock::now() > give_up) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

}  // namespace sdtk::runtime
