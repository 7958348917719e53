#include "dem/protocols/sweep_mpi.hpp"

#include <chrono>
#include <cstdlib>
#include <exception>
#include <thread>

#include <mpi.h>

#include "common/error.hpp"

namespace shakedown::dem::mpi {

namespace {

constexpr int kRequestTag = 1;  // worker → rank 0: [finished run index or −1, its row …]
constexpr int kAssignTag = 2;   // rank 0 → worker: the next run index, or −1: no more

void check(int code, const char* what) {
  if (code != MPI_SUCCESS) throw Error(std::string("MPI: ") + what + " failed");
}

}  // namespace

Session::Session(int* argc, char*** argv) {
  int provided = 0;
  check(MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
  require(provided >= MPI_THREAD_FUNNELED,
          "MPI: this MPI library does not allow threads beside the one calling MPI "
          "(MPI_THREAD_FUNNELED), which rank 0's runs need");
  check(MPI_Comm_rank(MPI_COMM_WORLD, &rank_), "MPI_Comm_rank");
  check(MPI_Comm_size(MPI_COMM_WORLD, &size_), "MPI_Comm_size");
}

Session::~Session() {
  // Wait for the other ranks without spinning (MPI_Finalize's barrier polls a core, and a
  // rank done early would take it from one still running on the same core), then finalise.
  MPI_Request request;
  if (MPI_Ibarrier(MPI_COMM_WORLD, &request) == MPI_SUCCESS)
    for (int done = 0; MPI_Test(&request, &done, MPI_STATUS_IGNORE) == MPI_SUCCESS && !done;)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
  MPI_Finalize();
}

void Session::abort(int status) {
  MPI_Abort(MPI_COMM_WORLD, status);
  std::_Exit(status);  // MPI_Abort does not return; this is for the compiler
}

int broadcast_from_root(int value) {
  check(MPI_Bcast(&value, 1, MPI_INT, 0, MPI_COMM_WORLD), "MPI_Bcast");
  return value;
}

namespace {
/// MPI_Ibcast waited for with a short sleep: the ranks wait here while rank 0 finishes its
/// last runs of a round and plans the next, and a blocking MPI_Bcast would spin a core
/// that rank 0's runs share.
void broadcast_politely(void* data, int count, MPI_Datatype type) {
  MPI_Request request;
  check(MPI_Ibcast(data, count, type, 0, MPI_COMM_WORLD, &request), "MPI_Ibcast");
  for (int done = 0;;) {
    check(MPI_Test(&request, &done, MPI_STATUS_IGNORE), "MPI_Test");
    if (done) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}
}  // namespace

std::vector<double> broadcast_from_root(std::vector<double> values) {
  int n = static_cast<int>(values.size());
  broadcast_politely(&n, 1, MPI_INT);
  values.resize(static_cast<std::size_t>(n));
  if (n > 0) broadcast_politely(values.data(), n, MPI_DOUBLE);
  return values;
}

int count_over_ranks(int value) {
  int sum = 0;
  check(MPI_Allreduce(&value, &sum, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD), "MPI_Allreduce");
  return sum;
}

std::vector<RunRow> distribute_runs(const Session& session, std::size_t n,
                                    const std::function<RunRow(std::size_t)>& run,
                                    const std::atomic<bool>* interrupt) {
  if (session.rank() != 0) {
    // A worker: ask, run, report with the next request, until rank 0 says there is no more.
    std::vector<double> message{-1.0};
    for (;;) {
      check(MPI_Send(message.data(), static_cast<int>(message.size()), MPI_DOUBLE, 0, kRequestTag,
                     MPI_COMM_WORLD),
            "MPI_Send");
      long long k = -1;
      check(MPI_Recv(&k, 1, MPI_LONG_LONG, 0, kAssignTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
            "MPI_Recv");
      if (k < 0) return {};
      const RunRow row = run(static_cast<std::size_t>(k));
      message.assign(1, static_cast<double>(k));
      message.insert(message.end(), row.begin(), row.end());
    }
  }

  // Rank 0: one shared counter for its own worker thread and the other ranks' requests.
  std::vector<RunRow> rows(n);
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  auto stopped = [&] { return failed.load() || (interrupt && interrupt->load()); };
  auto take = [&]() -> long long {
    if (stopped()) return -1;
    const std::size_t k = next.fetch_add(1);
    return k < n ? static_cast<long long>(k) : -1;
  };
  std::exception_ptr error;
  std::thread local([&] {
    try {
      for (long long k = take(); k >= 0; k = take())
        rows[static_cast<std::size_t>(k)] = run(static_cast<std::size_t>(k));
    } catch (...) {
      error = std::current_exception();
      failed = true;
    }
  });
  // The dispatcher polls (MPI_Iprobe and a short sleep) instead of blocking in MPI_Recv:
  // Open MPI's blocking receive spins, which would take a core from the runs.
  int working = session.size() - 1;
  std::vector<double> message;
  while (working > 0) {
    int waiting = 0;
    MPI_Status status;
    check(MPI_Iprobe(MPI_ANY_SOURCE, kRequestTag, MPI_COMM_WORLD, &waiting, &status), "MPI_Iprobe");
    if (!waiting) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      continue;
    }
    int count = 0;
    check(MPI_Get_count(&status, MPI_DOUBLE, &count), "MPI_Get_count");
    message.resize(static_cast<std::size_t>(count));
    check(MPI_Recv(message.data(), count, MPI_DOUBLE, status.MPI_SOURCE, kRequestTag,
                   MPI_COMM_WORLD, MPI_STATUS_IGNORE),
          "MPI_Recv");
    if (count > 0 && message[0] >= 0.0)
      rows[static_cast<std::size_t>(message[0])].assign(message.begin() + 1, message.end());
    long long k = take();
    check(MPI_Send(&k, 1, MPI_LONG_LONG, status.MPI_SOURCE, kAssignTag, MPI_COMM_WORLD),
          "MPI_Send");
    if (k < 0) --working;
  }
  local.join();
  if (error) std::rethrow_exception(error);
  return rows;
}

}  // namespace shakedown::dem::mpi
