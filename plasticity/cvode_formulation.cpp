// What both CVODE formulations share (cvode_formulation.hpp): layout, tolerances, energy
// bookkeeping, states and messages.

#include "plasticity/detail/cvode_formulation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace shakedown::plasticity::cvode {

namespace {

double channel_magnitude(const Channel& ch) {
  if (ch.kind == Channel::Kind::cosine)
    return std::max(std::abs(ch.base), std::abs(ch.base + ch.range));
  double m = 0.0;
  for (double v : ch.values) m = std::max(m, std::abs(v));
  return m;
}

}  // namespace

Formulation::Formulation(const ModelParameters& model, const LoadPath& path,
                         const IntegrationOptions& options)
    : model_(model), material_(model), path_(path), options_(options) {
  n_ = model.size();
  p_strain_ = path.p.control == Control::strain;
  q_strain_ = path.q.control == Control::strain;
  ratio_ = model.form == SurfaceForm::stress_ratio;
  dilatancy_on_ = model.dilatancy.rate > 0.0;
  radius_ = material_.radius;
  compliance_ = material_.compliance;
  recall_ = material_.recall;
  threshold_ = material_.threshold;
  failure_index_ = n_;
  for (int j = 0; j < n_; ++j)
    if (std::isinf(compliance_[j])) {
      failure_index_ = j;
      break;
    }
  int next = kFixedSlots;
  if (p_strain_) ip_ = next++;
  if (q_strain_) iq_ = next++;
  size_ = next;  // the formulations append their own states
}

void Formulation::start(double t, double /*t_next*/, double* y) {
  // Virgin state: α = 0, strains 0, stress at the path's start (a strain-controlled p
  // starts at the reference pressure, a strain-controlled q at 0).
  if (ip_ >= 0) y[ip_] = model_.elasticity.reference_pressure;
  if (iq_ >= 0) y[iq_] = 0.0;
  if (p_strain_) y[kEpsV] = path_.p.value(t);
  if (q_strain_) y[kGamma] = path_.q.value(t);
}

void Formulation::absolute_tolerances(double t0, double* at) {
  // options.absolute_tolerance is a strain; energies get it times the stress scale of the
  // path, stresses times the elastic modulus (the stress a strain error of atol makes),
  // backstresses times the element stiffness 1/c_j.
  const double p0 = p_strain_ ? model_.elasticity.reference_pressure : path_.p.value(t0);
  const double K0 = material_.bulk(std::max(p0, 1e-300)),
               G0 = material_.shear(std::max(p0, 1e-300));
  double scale = 0.0;
  scale = std::max(scale, p_strain_ ? std::abs(p0) + K0 * channel_magnitude(path_.p)
                                    : channel_magnitude(path_.p));
  scale = std::max(scale, q_strain_ ? G0 * channel_magnitude(path_.q) : channel_magnitude(path_.q));
  if (!(scale > 0.0) || !std::isfinite(scale)) scale = std::max(std::abs(p0), 1.0);
  stress_scale_ = scale;
  // A strain tolerance above the strains of the path would let the solver ignore them
  // (Δσ = 1e-8 gives strains ~1e-10): atol is capped at rtol × the deviatoric strain
  // scale, and the energies' tolerance follows the deviatoric work scale.
  const double q_mag = q_strain_ ? G0 * channel_magnitude(path_.q) : channel_magnitude(path_.q);
  const double strain_scale = q_mag / G0;
  double atol = options_.absolute_tolerance;
  if (strain_scale > 0.0 && std::isfinite(strain_scale))
    atol = std::min(atol, options_.relative_tolerance * strain_scale);
  const double energy_scale = q_mag > 0.0 && std::isfinite(q_mag) ? std::min(scale, q_mag) : scale;
  for (int i = 0; i < size_; ++i) at[i] = atol;
  for (int i = kWorkDev; i <= kStored; ++i) at[i] = atol * energy_scale;
  if (ip_ >= 0) at[ip_] = atol * K0;
  if (iq_ >= 0) at[iq_] = atol * G0;
  const double x_scale = ratio_ ? scale / std::max(std::abs(p0), 1e-300) : scale;
  own_tolerances(at, atol, x_scale);
}

void Formulation::rebase(double* y) {
  for (int i = 0; i < kFixedSlots; ++i) {
    base_[i] += y[i];
    y[i] = 0.0;
  }
}

// Stress-ratio form: the stored energy is the state function ψ = p Σ_j c_j α_j² / 2, so
// besides p Σ c_j α_j α̇_j its rate has ṗ Σ_j c_j α_j² / 2, which the dissipation (plastic
// work − ψ̇) gives back. Without it, ψ would drift in a periodic cycle of p.
void Formulation::add_pressure_term(const double* y, Rates& r) const {
  if (model_.form != SurfaceForm::stress_ratio || r.pdot == 0.0) return;
  double sum = 0.0;
  for (int j = 0; j < n_; ++j) {
    const double cj = compliance_[j];
    if (!std::isfinite(cj)) continue;
    const double aj = backstress(j, r, y);
    sum += 0.5 * cj * aj * aj;
  }
  r.stored_rate += r.pdot * sum;
  r.dissipation_rate -= r.pdot * sum;
}

void Formulation::fill_rhs(const Rates& r, double* ydot) const {
  ydot[kGamma] = r.gamma_dot;
  ydot[kEpsV] = r.eps_v_dot;
  ydot[kGammaP] = r.gamma_p_dot;
  ydot[kEpsVP] = r.eps_v_p_dot;
  ydot[kWorkDev] = r.q * r.gamma_dot;
  ydot[kWorkTotal] = r.p * r.eps_v_dot + r.q * r.gamma_dot;
  ydot[kPlasticWork] = r.q * r.gamma_p_dot + r.p * r.eps_v_p_dot;
  ydot[kDissipation] = r.dissipation_rate;
  ydot[kStored] = r.stored_rate;
  if (ip_ >= 0) ydot[ip_] = r.pdot;
  if (iq_ >= 0) ydot[iq_] = r.qdot;
}

int Formulation::finish_rhs(double t, const double* y, Rates& r, double* ydot) {
  add_pressure_term(y, r);
  fill_rhs(r, ydot);
  for (int i = 0; i < size_; ++i)
    if (!std::isfinite(ydot[i])) {
      rhs_problem_ = "the rate of state component " + std::to_string(i) + " is " +
                     number_text(ydot[i]) + " at t = " + number_text(t);
      return 1;
    }
  return 0;
}

State Formulation::make_state(double t, const double* y) const {
  State st;
  st.t = t;
  st.p = p_of(t, y);
  st.q = q_of(t, y);
  st.eps_v = eps_v_of(t, y);
  st.gamma = gamma_of(t, y);
  st.eps_v_p = total(y, kEpsVP);
  st.gamma_p = total(y, kGammaP);
  st.work_dev = total(y, kWorkDev);
  st.work_total = total(y, kWorkTotal);
  st.plastic_work = total(y, kPlasticWork);
  st.dissipation = total(y, kDissipation);
  st.stored_energy = total(y, kStored);
  const double x = material_.driving(st.p, st.q);
  st.backstress.resize(n_);
  fill_surfaces(y, x, st);
  return st;
}

std::string Formulation::describe(double t, const double* y) const {
  std::ostringstream os;
  os.precision(8);
  os << "t = " << t << " (γ = " << gamma_of(t, y) << ", q = " << q_of(t, y)
     << ", p = " << p_of(t, y)
     << ", active surfaces = " << active_surfaces(y, material_.driving(p_of(t, y), q_of(t, y)))
     << ")";
  return os.str();
}

std::string Formulation::suggestion() const {
  std::ostringstream os;
  os << "try loosening relative_tolerance (now " << options_.relative_tolerance
     << "), raising max_steps (now " << options_.max_steps << ")";
  if (!model_.rate_independent()) {
    os << ", a larger viscosity (now " << model_.viscosity << ")";
    if (options_.integrator == Integrator::cvode_adams) os << " or the stiff cvode-bdf integrator";
  }
  return os.str();
}

}  // namespace shakedown::plasticity::cvode
