// The input files as Python objects: scenes, models, paths and fit files, read and validated
// by the libraries' own readers (so a bad file raises shakedown.Error with the message the
// command line prints).
#include <fmt/format.h>
#include <pybind11/stl.h>

#include "calibration/fit.hpp"
#include "common/error.hpp"
#include "dem/scene/scene.hpp"
#include "plasticity/model.hpp"
#include "plasticity/path.hpp"
#include "python/convert.hpp"

namespace shakedown::python {

namespace {

py::dict keys_as_dicts(const std::vector<input::KeyDoc>& keys) {
  py::dict out;
  for (const input::KeyDoc& k : keys) {
    py::dict d;
    d["type"] = k.type;
    d["default"] = k.fallback;
    d["allowed"] = k.allowed;
    d["meaning"] = k.meaning;
    out[py::str(k.table.empty() ? k.key : k.table + "." + k.key)] = d;
  }
  return out;
}

std::string control_name(plasticity::Control c) {
  return c == plasticity::Control::stress ? "stress" : "strain";
}

void bind_scene(py::module_& m) {
  py::class_<dem::Scene>(m, "Scene",
                         "A validated DEM scene (dem/scene/scene.hpp). Read one with read_scene(); "
                         "change it with with_overrides().")
      .def_readonly("source", &dem::Scene::source, "the file it was read from")
      .def_property_readonly(
          "units",
          [](const dem::Scene& s) { return s.units == dem::UnitSystem::si ? "SI" : "reduced"; })
      .def_property_readonly("grain_count", [](const dem::Scene& s) { return s.grains.count; })
      .def_property_readonly("seed", [](const dem::Scene& s) { return s.grains.seed; })
      .def_property_readonly(
          "p0", [](const dem::Scene& s) { return s.loading.p0; }, "confining pressure P0 [stress]")
      .def_property_readonly(
          "amplitude", [](const dem::Scene& s) { return s.loading.amplitude; },
          "relative amplitude Δσ [1]")
      .def_property_readonly(
          "period", [](const dem::Scene& s) { return s.loading.period; }, "load period t0 [time]")
      .def_property_readonly("cycles", [](const dem::Scene& s) { return s.loading.cycles; })
      .def_property_readonly("threads", [](const dem::Scene& s) { return s.integration.threads; })
      .def_property_readonly("time_scale", &dem::Scene::time_scale, "t_s = λ √(ρ/k_n)")
      .def_property_readonly("stress_unit", &dem::Scene::stress_unit)
      .def_property_readonly("time_unit", &dem::Scene::time_unit)
      .def(
          "to_toml", [](const dem::Scene& s) { return dem::to_toml(s); },
          "the resolved scene (every key) as TOML text")
      .def(
          "with_overrides",
          [](const dem::Scene& s, const py::object& overrides) {
            return dem::parse_scene(dem::to_toml(s), s.source, override_strings(overrides));
          },
          py::arg("overrides"),
          "a copy with {\"section.key\": value} applied and validated, as --set does")
      .def("__repr__", [](const dem::Scene& s) {
        return fmt::format("<shakedown.Scene {}: {} disks, Δσ = {:g}, {} cycles>", s.source,
                           s.grains.count, s.loading.amplitude, s.loading.cycles);
      });
  m.def(
      "read_scene",
      [](const std::string& path, const py::object& overrides) {
        return dem::read_scene(path, override_strings(overrides));
      },
      py::arg("path"), py::arg("overrides") = py::none(),
      "Reads and validates a TOML scene; overrides is a dict {\"section.key\": value}, "
      "applied as `--set section.key=value` is. Raises shakedown.Error naming the file, key "
      "and allowed range.");
  m.def(
      "parse_scene",
      [](const std::string& text, const std::string& source, const py::object& overrides) {
        return dem::parse_scene(text, source, override_strings(overrides));
      },
      py::arg("text"), py::arg("source") = "<string>", py::arg("overrides") = py::none(),
      "A scene from TOML text (source names it in messages).");
}

void bind_model(py::module_& m) {
  using plasticity::ModelParameters;
  py::class_<ModelParameters>(m, "Model",
                              "A validated nested-surface model (plasticity/model.hpp).")
      .def_readonly("name", &ModelParameters::name)
      .def_property_readonly("form",
                             [](const ModelParameters& p) {
                               return p.form == plasticity::SurfaceForm::stress ? "stress"
                                                                                : "stress_ratio";
                             })
      .def_property_readonly("size", &ModelParameters::size, "number of surfaces")
      .def_property_readonly("radii",
                             [](const ModelParameters& p) {
                               std::vector<double> v;
                               for (const auto& s : p.surfaces) v.push_back(s.radius);
                               return to_array(v);
                             })
      .def_property_readonly("moduli",
                             [](const ModelParameters& p) {
                               std::vector<double> v;
                               for (const auto& s : p.surfaces) v.push_back(s.modulus);
                               return to_array(v);
                             })
      .def_property_readonly("recall",
                             [](const ModelParameters& p) {
                               std::vector<double> v;
                               for (const auto& s : p.surfaces) v.push_back(s.recall);
                               return to_array(v);
                             })
      .def_property_readonly("shear_modulus",
                             [](const ModelParameters& p) { return p.elasticity.shear_modulus; })
      .def_property_readonly("bulk_modulus",
                             [](const ModelParameters& p) { return p.elasticity.bulk_modulus; })
      .def_readonly("viscosity", &ModelParameters::viscosity)
      .def_readonly("stress_unit", &ModelParameters::stress_unit)
      .def_readonly("time_unit", &ModelParameters::time_unit)
      .def_property_readonly("rate_independent", &ModelParameters::rate_independent)
      .def(
          "to_toml", [](const ModelParameters& p) { return plasticity::to_toml(p); },
          "the model as TOML that read_model() reads back to the same values")
      .def("__repr__", [](const ModelParameters& p) {
        return fmt::format("<shakedown.Model {}: {} surfaces>", p.name, p.size());
      });
  m.def(
      "read_model",
      [](const std::string& path, const py::object& overrides) {
        return plasticity::load_model(path, override_strings(overrides));
      },
      py::arg("path"), py::arg("overrides") = py::none(),
      "Reads and validates a model file; overrides is a dict {\"table.key\": value} applied as "
      "`shakedown model … --set table.key=value` is. Raises shakedown.Error as `shakedown "
      "model` does.");
  m.def(
      "parse_model",
      [](const std::string& text, const std::string& source, const py::object& overrides) {
        return plasticity::parse_model(text, source, override_strings(overrides));
      },
      py::arg("text"), py::arg("source") = "<string>", py::arg("overrides") = py::none(),
      "A model from TOML text (source names it in messages).");
}

void bind_path(py::module_& m) {
  using plasticity::LoadPath;
  py::class_<LoadPath>(m, "Path", "A loading path of one material point (plasticity/path.hpp).")
      .def_readonly("description", &LoadPath::description)
      .def_readonly("period", &LoadPath::period, "cycle length [time]")
      .def_property(
          "cycles", [](const LoadPath& p) { return p.cycles; },
          [](LoadPath& p, int cycles) {
            // The path files' range; a table path must also reach the new end (as the
            // readers and `model run --cycles` require).
            const std::string where =
                fmt::format("Path.cycles = {} ({})", cycles,
                            p.source_file.empty() ? p.description : p.source_file);
            require(cycles >= 1 && cycles <= 100'000'000,
                    fmt::format("{}: must be in 1 … 100000000", where));
            LoadPath changed = p;
            changed.cycles = cycles;
            check_path_length(changed, where);
            p.cycles = cycles;
          },
          "cycles the path runs (settable; a run takes a copy of the path when it starts)")
      .def_readonly("p0", &LoadPath::p0, "the DEM path's P0 (0 for other paths)")
      .def_readonly("amplitude", &LoadPath::amplitude, "the DEM path's Δσ (0 for other paths)")
      .def_readonly("stress_unit", &LoadPath::stress_unit)
      .def_readonly("time_unit", &LoadPath::time_unit)
      .def_property_readonly("end_time", &LoadPath::end_time)
      .def_property_readonly(
          "p_control", [](const LoadPath& p) { return control_name(p.p.control); },
          "\"stress\" (p) or \"strain\" (ε_v)")
      .def_property_readonly(
          "q_control", [](const LoadPath& p) { return control_name(p.q.control); },
          "\"stress\" (q) or \"strain\" (γ)")
      .def(
          "values",
          [](const LoadPath& p,
             const py::array_t<double, py::array::c_style | py::array::forcecast>& t) {
            py::array_t<double> first(t.request().size), second(t.request().size);
            for (py::ssize_t i = 0; i < t.size(); ++i) {
              first.mutable_data()[i] = p.p.value(t.data()[i]);
              second.mutable_data()[i] = p.q.value(t.data()[i]);
            }
            return py::make_tuple(first, second);
          },
          py::arg("t"), "the prescribed (p or ε_v, q or γ) at the times t, as two arrays")
      .def("__repr__",
           [](const LoadPath& p) { return fmt::format("<shakedown.Path {}>", p.description); });
  m.def(
      "read_path",
      [](const std::string& path, const py::object& overrides) {
        return plasticity::load_path(path, override_strings(overrides));
      },
      py::arg("path"), py::arg("overrides") = py::none(),
      "A path file (TOML with a [path] table; relative files beside it; or a DEM run file); "
      "overrides is a dict {\"path.key\": value}, as for read_scene.");
  m.def(
      "parse_path",
      [](const std::string& text, const std::string& source, const std::string& directory,
         const py::object& overrides) {
        return plasticity::parse_path(text, source, directory, override_strings(overrides));
      },
      py::arg("text"), py::arg("source") = "<string>", py::arg("directory") = ".",
      py::arg("overrides") = py::none(), "A path from TOML text.");
  m.def("dem_path", &plasticity::cyclic_biaxial_path, py::arg("p0"), py::arg("amplitude"),
        py::arg("period"), py::arg("cycles"),
        "The DEM biaxial path: σ_1 = P0, σ_2 = P0 [1 + (Δσ/2)(1 − cos 2πt/t0)].");
  m.def("path_from_run", &plasticity::path_from_dem_file, py::arg("run_file"),
        py::arg("require_cycles") = true,
        "The path a DEM run applied, rebuilt from its /meta and checked against /history.");
}

void bind_fit_spec(py::module_& m) {
  using calibration::FitSpec;
  py::class_<FitSpec>(m, "FitSpec", "A validated fit file (calibration/fit.hpp).")
      .def_readonly("source", &FitSpec::source)
      .def_readonly("fit_runs", &FitSpec::fit_runs, "DEM run files fitted")
      .def_readonly("validation_runs", &FitSpec::validation_runs, "DEM run files judged")
      .def_readonly("surfaces", &FitSpec::surfaces)
      .def_property(
          "max_evaluations", [](const FitSpec& s) { return s.max_evaluations; },
          [](FitSpec& s, int n) {
            require(n >= 1, fmt::format("FitSpec.max_evaluations = {} must be ≥ 1", n));
            s.max_evaluations = n;
          },
          "model evaluations over both optimiser stages (settable)")
      .def_property(
          "threads", [](const FitSpec& s) { return s.threads; },
          [](FitSpec& s, int n) {
            require(n >= 0 && n <= 1024,
                    fmt::format("FitSpec.threads = {} must be in 0 … 1024", n));
            s.threads = n;
          },
          "groups of runs evaluated at a time, 0 = the cores (settable, as fit --threads)")
      .def_property_readonly("parameters",
                             [](const FitSpec& s) {
                               py::dict out;
                               for (const calibration::ParameterSpec& p : s.parameters) {
                                 py::dict d;
                                 d["fitted"] = p.fitted;
                                 d["value"] = p.value;
                                 d["lower"] = p.lower;
                                 d["upper"] = p.upper;
                                 d["scale"] = p.log_scale ? "log" : "linear";
                                 out[py::str(p.name)] = d;
                               }
                               return out;
                             })
      .def("start_from", &calibration::start_from_report, py::arg("report"),
           "Starts every fitted parameter at an earlier fit's best point (its report folder or "
           "report.json), as fit --start-from does.")
      .def("__repr__", [](const FitSpec& s) {
        return fmt::format("<shakedown.FitSpec {}: {} fitting, {} validation runs>", s.source,
                           s.fit_runs.size(), s.validation_runs.size());
      });
  m.def(
      "read_fit",
      [](const std::string& path, const py::object& overrides) {
        return calibration::load_fit_spec(path, override_strings(overrides));
      },
      py::arg("path"), py::arg("overrides") = py::none(),
      "Reads and validates a fit file (relative run files beside it); overrides is a dict "
      "{\"table.key\": value} ({\"parameters.recall.value\": 0.1}) applied as `shakedown fit "
      "--set` does.");
  m.def(
      "parse_fit",
      [](const std::string& text, const std::string& source, const std::string& directory,
         const py::object& overrides) {
        return calibration::parse_fit_spec(text, source, directory, override_strings(overrides));
      },
      py::arg("text"), py::arg("source") = "<string>", py::arg("directory") = ".",
      py::arg("overrides") = py::none(), "A fit file from TOML text.");
}

}  // namespace

void bind_inputs(py::module_& m) {
  bind_scene(m);
  bind_model(m);
  bind_path(m);
  bind_fit_spec(m);
  m.def(
      "keys",
      [](const std::string& kind) {
        if (kind == "scene") return keys_as_dicts(dem::scene_keys());
        if (kind == "model") return keys_as_dicts(plasticity::model_file_keys());
        if (kind == "path") return keys_as_dicts(plasticity::path_file_keys());
        if (kind == "fit") return keys_as_dicts(calibration::fit_file_keys());
        throw Error(
            fmt::format("keys: unknown kind \"{}\"; allowed: scene, model, path, fit", kind));
      },
      py::arg("kind"),
      "Every key of an input file (\"scene\", \"model\", \"path\", \"fit\"): {\"table.key\": "
      "{type, default, allowed, meaning}}, as `shakedown keys KIND` lists them.");
}

}  // namespace shakedown::python
