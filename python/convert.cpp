#include "python/convert.hpp"

#include <array>
#include <thread>

#include <fmt/format.h>

namespace shakedown::python {

namespace {

// The flags of the live guards, which the signal handler sets: a fixed table of atomic
// pointers, because a handler may only touch lock-free atomics. Slots are taken and given
// back with the GIL held.
constexpr int kSlots = 256;
std::array<std::atomic<InterruptFlags*>, kSlots> g_live{};
// The thread that imported the module: Python's main thread, the one signals reach.
const std::thread::id g_main_thread = std::this_thread::get_id();

extern "C" void on_interrupt(int) {
  // `signal` first: a call that sees `stop` set by Ctrl-C also sees why.
  for (auto& slot : g_live)
    if (InterruptFlags* flags = slot.load()) {
      flags->signal.store(true);
      flags->stop.store(true);
    }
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

namespace {

/// A TOML basic string: the escapes TOML and JSON share.
std::string toml_string(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      out += fmt::format("\\u{:04x}", static_cast<unsigned char>(c));
    } else {
      out += c;
    }
  }
  return out + "\"";
}

/// The override text of one value; `nested`: an array's element, where a string is quoted.
std::string override_value(const py::handle& value, const std::string& key, bool nested) {
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::str>(value))
    return nested ? toml_string(value.cast<std::string>()) : value.cast<std::string>();
  if (py::isinstance<py::int_>(value)) return py::str(value).cast<std::string>();
  if (py::isinstance<py::float_>(value)) return fmt::format("{:.17g}", value.cast<double>());
  if (py::isinstance<py::sequence>(value)) {
    std::string out = "[";
    for (const py::handle item : value.cast<py::sequence>())
      out += (out.size() > 1 ? ", " : "") + override_value(item, key, true);
    return out + "]";
  }
  // numpy's scalars: its integers have __index__, its floats __float__.
  if (py::hasattr(value, "__index__"))
    return py::str(py::reinterpret_steal<py::object>(PyNumber_Index(value.ptr())))
        .cast<std::string>();
  if (py::hasattr(value, "__float__"))
    return fmt::format("{:.17g}",
                       py::float_(py::reinterpret_borrow<py::object>(value)).cast<double>());
  throw py::type_error(fmt::format(
      "override {}: the value must be a bool, int, float, str or a list of them, not {}", key,
      py::str(py::type::handle_of(value).attr("__name__")).cast<std::string>()));
}

}  // namespace

std::vector<std::string> override_strings(const py::object& overrides) {
  std::vector<std::string> out;
  if (overrides.is_none()) return out;
  if (!py::isinstance<py::dict>(overrides))
    throw py::type_error("overrides must be a dict {\"section.key\": value}");
  for (const auto& [key, value] : overrides.cast<py::dict>()) {
    const std::string name = py::str(key).cast<std::string>();
    out.push_back(name + "=" + override_value(value, name, false));
  }
  return out;
}

InterruptGuard::InterruptGuard() {
  for (int i = 0; i < kSlots && slot_ < 0; ++i)
    if (g_live[i].load() == nullptr) {
      g_live[i].store(&flags_);
      slot_ = i;
    }
  if (std::this_thread::get_id() != g_main_thread) return;
  struct sigaction action {};
  action.sa_handler = on_interrupt;
  sigemptyset(&action.sa_mask);
  installed_ = sigaction(SIGINT, &action, &previous_) == 0;
}

InterruptGuard::~InterruptGuard() {
  if (installed_) sigaction(SIGINT, &previous_, nullptr);
  if (slot_ >= 0) g_live[slot_].store(nullptr);
}

const std::atomic<bool>* InterruptGuard::flag() const {
  return &flags_.stop;
}

bool InterruptGuard::interrupted() const {
  return flags_.stop.load();
}

bool InterruptGuard::signalled() const {
  return flags_.signal.load();
}

void InterruptGuard::stop() const {
  flags_.stop.store(true);
}

void raise_if_signalled(const InterruptGuard& guard, const std::string& what) {
  if (!guard.signalled() || !guard.on_main_thread()) return;
  // Python's handler runs as for a signal that arrives between two bytecodes: the default
  // one raises KeyboardInterrupt, a script's own (signal.signal) does what it does. A
  // handler set to SIG_IGN or SIG_DFL makes PyErr_SetInterrupt do nothing.
  PyErr_SetInterrupt();
  if (PyErr_CheckSignals() == 0) return;
  py::error_already_set raised;
  const py::object value = raised.value();
  if (!what.empty()) {
    if (raised.matches(PyExc_KeyboardInterrupt) && py::len(value.attr("args")) == 0)
      value.attr("args") = py::make_tuple(what);
    else if (py::hasattr(value, "add_note"))
      value.attr("add_note")(what);
  }
  throw raised;
}

Callback::Callback(py::object function, const InterruptGuard& guard)
    : function_(std::move(function)), guard_(&guard) {}

void Callback::rethrow() const {
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
}

}  // namespace shakedown::python
