#include "python/convert.hpp"

#include <thread>

#include <fmt/format.h>

namespace shakedown::python {

namespace {

std::atomic<bool> g_interrupted{false};
int g_guards = 0;  // guards alive; touched with the GIL held
// The thread that imported the module: Python's main thread, the one signals reach.
const std::thread::id g_main_thread = std::this_thread::get_id();

extern "C" void on_interrupt(int) {
  g_interrupted.store(true);
}

}  // namespace

py::array_t<double> to_array(const std::vector<double>& values) {
  py::array_t<double> a(static_cast<py::ssize_t>(values.size()));
  std::copy(values.begin(), values.end(), a.mutable_data());
  return a;
}

py::dict table_columns(const Table& table) {
  py::dict d;
  for (const Column& c : table.columns()) d[py::str(c.name)] = to_array(c.values);
  return d;
}

py::dict table_units(const Table& table) {
  py::dict d;
  for (const Column& c : table.columns()) d[py::str(c.name)] = c.unit;
  return d;
}

py::dict units_of(const Table& history, const Table& cycles) {
  py::dict d;
  d["history"] = table_units(history);
  d["cycles"] = table_units(cycles);
  return d;
}

std::vector<std::string> override_strings(const py::object& overrides) {
  std::vector<std::string> out;
  if (overrides.is_none()) return out;
  if (!py::isinstance<py::dict>(overrides))
    throw py::type_error("overrides must be a dict {\"section.key\": value}");
  for (const auto& [key, value] : overrides.cast<py::dict>()) {
    std::string text;
    if (py::isinstance<py::bool_>(value))
      text = value.cast<bool>() ? "true" : "false";
    else if (py::isinstance<py::int_>(value))
      text = py::str(value).cast<std::string>();
    else if (py::isinstance<py::float_>(value))
      text = fmt::format("{:.17g}", value.cast<double>());
    else if (py::isinstance<py::str>(value))
      text = value.cast<std::string>();
    else
      throw py::type_error(fmt::format("override {}: the value must be a bool, int, float or str",
                                       py::str(key).cast<std::string>()));
    out.push_back(py::str(key).cast<std::string>() + "=" + text);
  }
  return out;
}

InterruptGuard::InterruptGuard() {
  if (g_guards++ == 0) g_interrupted.store(false);
  if (std::this_thread::get_id() != g_main_thread) return;
  struct sigaction action {};
  action.sa_handler = on_interrupt;
  sigemptyset(&action.sa_mask);
  installed_ = sigaction(SIGINT, &action, &previous_) == 0;
}

InterruptGuard::~InterruptGuard() {
  if (installed_) sigaction(SIGINT, &previous_, nullptr);
  --g_guards;
}

const std::atomic<bool>* InterruptGuard::flag() const {
  return &g_interrupted;
}

bool InterruptGuard::interrupted() const {
  return g_interrupted.load();
}

void InterruptGuard::stop() const {
  g_interrupted.store(true);
}

Callback::Callback(py::object function, const InterruptGuard& guard)
    : function_(std::move(function)), guard_(&guard) {}

void Callback::rethrow() const {
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
}

}  // namespace shakedown::python
