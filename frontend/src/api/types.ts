// Shapes of the ShockLab API (backend/api/schemas.py, services/views.py, diagnostics/result.py).

export type Grade = "fail" | "acceptable" | "strong" | "very_good";
export type WheelId = "FL" | "FR" | "RL" | "RR";
export type AxleName = "front" | "rear";

export interface TokenResponse {
  access_token: string;
  token_type: string;
  expires_in: number;
}

export interface Page<T> {
  items: T[];
  total: number;
  limit: number;
  offset: number;
}

export interface Vehicle {
  id: number;
  vin: string;
  registration: string | null;
  make: string | null;
  model: string | null;
  year: number | null;
  vehicle_model_name: string | null;
  created_at: string;
  updated_at: string;
}

export type Severity = "ok" | "advisory" | "retest" | "fail";

/** One wheel's decision (the service's verdict rules): the same words on every page. */
export interface Verdict {
  code: string;
  severity: Severity;
  headline: string;
  action: string | null;
}

/** An axle's decision: both wheels' findings and the left/right criteria together. */
export interface AxleVerdict {
  axle: AxleName;
  code: string;
  severity: Severity;
  headline: string;
  actions: string[];
}

/** The visit's decision: the worst axle's, with every action, the most serious first. */
export interface VehicleVerdict {
  code: string;
  severity: Severity;
  headline: string;
  actions: string[];
}

export interface LastTest {
  test_session_id: number;
  tested_at: string;
  axle_verdicts: AxleVerdict[];
  vehicle_verdict: VehicleVerdict | null;
  simulated: boolean;
}

export interface VehicleListItem extends Vehicle {
  last_test: LastTest | null;
}

export interface HistoryPoint {
  measurement_id: number;
  test_session_id: number;
  tested_at: string;
  wheel: WheelId;
  /** joint_play: a lateral-mode test, no Phi_min, grade or EGEA verdict (null). */
  test_kind?: "phase" | "joint_play";
  phi_min_deg: number | null;
  grade: Grade | null;
  egea_pass: boolean | null;
  simulated: boolean;
  friction_warning: string | null;
  joint_play_condition?: string | null;
  joint_play_warning?: string | null;
  verdict_code: string;
  verdict_severity: Severity;
  verdict_headline: string;
}

export interface VehicleDetail extends Vehicle {
  test_sessions: { id: number; started_at: string; odometer_km: number | null }[];
  history: HistoryPoint[];
}

export interface VehicleModelInfo {
  name: string;
  kind: string;
  description: string;
  source: string;
}

export interface CalibrationPoint {
  theta1: number;
  damper_scale: number;
  in_table: boolean;
  phi_min_deg: number | null;
  f_at_phi_min_hz: number | null;
  band_edge: boolean;
}

export interface CalibrationCurve {
  vehicle: string;
  model: "linear" | "nonlinear";
  points: CalibrationPoint[];
  theta1_at_phi_min_deg: Record<string, number | null>;
}

export interface Notice {
  code: string;
  message: string;
}

export interface Curves {
  f_hz: number[];
  phi_deg: number[];
  phi_uncorrected_deg: number[];
  dyn_stiffness_n_per_m: number[];
  [key: string]: (number | null)[];
}

export interface FrictionResult {
  status: "done" | "pending" | "failed" | "unavailable" | "undetermined";
  estimate_n: number | null;
  uncertainty_n: number | null;
  damper_scale: number | null;
  phi_min_contribution_deg: number | null;
  damper_only_phi_min_deg: number | null;
  damper_only_grade: Grade | null;
  warning: string | null;
  message: string | null;
  job_id: number | null;
}

export interface EgeaResult {
  source: string;
  band_hz: [number, number];
  threshold_deg: number;
  phi_min_deg: number | null;
  f_hz: number | null;
  passed: boolean;
}

/** What every result has, whichever test it is. */
interface ResultBase {
  wheel: WheelId | null;
  simulated: boolean;
  model: { name: string | null; identified: boolean };
  friction: FrictionResult | null;
  warnings: Notice[];
  /** Absent in results stored before the data-quality checks existed. */
  data_quality?: DataQuality;
  static_load_n: number;
  code_version: string;
  lateral?: LateralResult | null;
  /** Null only in a result stored before verdicts; the service judges what it returns. */
  verdict: Verdict | null;
}

/** One data-quality check of a recording. */
export interface DataCheck {
  code: string;
  passed: boolean;
  value: number | null;
  limit: string | number | null;
  message: string;
}

/** ok; doubtful (graded, check what the failed checks say); unusable (no grade). */
export interface DataQuality {
  status: "ok" | "doubtful" | "unusable";
  checks: DataCheck[];
}

/** A phase-angle test (vertical or mixed platform mode): the whole phase-angle diagnosis.
 * Unusable data leave the grade, EGEA and theta1 null; a tyre that left the plate leaves
 * Phi_min null (grade "fail"): `data_quality` says why. */
export interface PhaseResult extends ResultBase {
  /** Absent in results stored before joint-play tests existed. */
  test_kind?: "phase";
  phi_min_deg: number | null;
  phi_min_uncertainty_deg: number | null;
  f_at_phi_min_hz: number | null;
  phi_min_uncorrected_deg: number | null;
  f_at_phi_min_uncorrected_hz: number | null;
  band_hz: [number, number];
  band_edge_minimum: boolean | null;
  grade: Grade | null;
  grade_words: string | null;
  grade_scheme: string;
  egea_pass: boolean | null;
  egea: EgeaResult | null;
  eusama_adhesion_pct: number;
  f_at_eusama_min_hz: number;
  rfa_max_pct: number;
  tyre_rigidity_n_per_mm: number;
  tyre_rigidity_flag: "low" | "high" | null;
  theta1_estimate: { linear: number | null; nonlinear: number | null } | null;
  curve: Curves;
}

/** The phase-angle fields, all null in a joint-play test (they do not apply). */
type NoPhase = { [K in Exclude<keyof PhaseResult, keyof ResultBase | "test_kind">]: null };

/** A joint-play test (lateral platform mode): W_y and the joint condition, no phase angle. */
export interface JointPlayResult extends ResultBase, NoPhase {
  test_kind: "joint_play";
  friction: null;
  lateral: LateralResult;
}

export type AnalysisResult = PhaseResult | JointPlayResult;

export function isJointPlay(r: AnalysisResult): r is JointPlayResult {
  return r.test_kind === "joint_play";
}

/** One suspension condition's simulated W_y reference against the measured curve. */
export interface LateralReference {
  condition: string;
  probability: number;
  damper_scale: number;
  f_hz: number[];
  w_y: number[];
}

/** Lateral stiffness index W_y(f) and the joint-play verdict (multi-purpose platform). */
export interface LateralResult {
  mode: "vertical" | "lateral" | "mixed";
  w_y_curve: { f_hz: number[]; w_y: number[] };
  w_y_mean: number;
  w_y_max: number;
  f_at_w_y_max_hz: number;
  model: string | null;
  /** A condition name, "inconclusive" (none at 90 %), or null without a corner model. */
  condition: string | null;
  confidence: number | null;
  /** Probability of play at any joint. */
  play_probability?: number | null;
  /** Inconclusive cases: the platform mode that would settle it (null: none would). */
  recommended_mode?: "vertical" | "lateral" | "mixed" | null;
  warning: string | null;
  references: LateralReference[] | null;
}

export interface Measurement {
  id: number;
  test_session_id: number;
  wheel: WheelId;
  simulated: boolean;
  filename: string;
  sha256: string;
  sample_rate_hz: number;
  duration_s: number;
  created_at: string;
  code_version: string | null;
  result: AnalysisResult | null;
  /** current: the wheel's result in the visit; superseded: replaced by a re-test; void: declared wrong. */
  status: "current" | "superseded" | "void";
  superseded_by: number | null;
  note: string | null;
  void_reason: string | null;
  voided_at: string | null;
}

export interface AxleRelative {
  phi_min_pct: number;
  rfa_max_pct: number;
  rigidity_pct: number;
  phi_min_limit_pct: number;
  rfa_max_limit_pct: number;
  rigidity_limit_pct: number;
  source: string;
  passed: boolean;
}

export interface SessionAxle {
  axle: AxleName;
  left_measurement_id: number | null;
  right_measurement_id: number | null;
  relative: AxleRelative | null;
  /** Why the relative criteria were not applied (a joint-play wheel), if so. */
  relative_note?: string | null;
}

export interface TestSession {
  id: number;
  vehicle_id: number;
  vehicle: Omit<Vehicle, "created_at" | "updated_at">;
  started_at: string;
  odometer_km: number | null;
  technician: string | null;
  stand: string | null;
  tyre_pressures_bar: Record<string, number>;
  simulated: boolean;
  measurements: Measurement[];
  axles: SessionAxle[];
  axle_verdicts: AxleVerdict[];
  vehicle_verdict: VehicleVerdict | null;
}

export interface Job {
  id: number;
  kind: string;
  status: "queued" | "running" | "done" | "failed";
  progress: number;
  message: string | null;
  error: string | null;
  result: Record<string, unknown> | null;
  attempts: number;
  created_at: string;
  started_at: string | null;
  finished_at: string | null;
}

export interface UploadAnswer {
  id: number;
  test_session_id: number;
  vehicle_id: number;
  result: AnalysisResult;
  /** A repeated upload (same file, or the same Idempotency-Key): the first answer, nothing new stored. */
  already_stored: boolean;
}

export const EFFECTS = [
  "sliding_friction",
  "wheel_hop",
  "damper_power_law",
  "progressive_spring",
  "tyre_nonlinearity",
  "plate_inertia",
] as const;
export type Effect = (typeof EFFECTS)[number];

export type PlatformMode = "vertical" | "lateral" | "mixed";

export interface SimulationRequest {
  vehicle_model: string;
  /** Quarter car only. */
  model?: "linear" | "nonlinear";
  setting?: number;
  damper_scale?: number;
  theta1?: number;
  without?: Effect[];
  friction_n?: number;
  /** MacPherson corner only: joint condition and platform mode (lateral: joint-play test). */
  condition?: string;
  mode?: PlatformMode;
  noise: boolean;
  seed?: number;
  wheel: WheelId;
  store?: { vin: string; odometer_km?: number };
}

export interface QuarterCarSimulation {
  vehicle_model: string;
  damper_scale: number;
  theta1: number;
  theta1_source: string;
  effects: string[];
  ats1_n: number;
}

export interface CornerSimulation {
  vehicle_model: string;
  condition: string;
  mode: PlatformMode;
  damper_scale: number;
}

export interface SimulationAnswer {
  simulation: QuarterCarSimulation | CornerSimulation;
  stored: { id: number; test_session_id: number; vehicle_id: number } | null;
  result: AnalysisResult;
}

export interface ReplayToken {
  url: string;
}

// Model-discrepancy runs (backend/diagnostics/discrepancy/result.py, routers/discrepancy_runs.py).

export const DISCREPANCY_EFFECTS = [
  "sliding_friction",
  "wheel_hop",
  "damper_power_law",
  "progressive_spring",
  "tyre_nonlinearity",
] as const;
export type DiscrepancyEffect = (typeof DISCREPANCY_EFFECTS)[number];

export interface DiscrepancyRequest {
  measurement_ids: number[];
  base: { model: "linear" | "nonlinear"; without: DiscrepancyEffect[] };
}

export interface DiscrepancyWhere {
  feature: string;
  f_lo_hz: number;
  f_hi_hz: number;
  difference: number;
  unit: string;
  significance: number;
  measured: number;
  model: number;
  message: string;
}

export interface DiscrepancyTrial {
  effect: string;
  score_delta: number;
  params: Record<string, number>;
  gap_after: number;
  screened: boolean;
  /** joint_backlash (lateral workflow): the joint tried. */
  joint?: string | null;
}

export interface DiscrepancyStep {
  effect: string;
  kind: "structural" | "parametric";
  params: Record<string, number>;
  uncertainty: Record<string, number>;
  score_delta: number;
  gap_after: number;
  variance_after: number;
  trials: DiscrepancyTrial[];
  /** joint_backlash: the joint named, and other joints that fit about as well. */
  joint?: string | null;
  alternatives?: string[];
}

export interface DiscrepancyCurveSet {
  recording: string;
  f_hz: number[];
  measured: number[];
  base: number[] | null;
  enlarged: number[] | null;
}

export interface DiscrepancyFeatureGap {
  feature: string;
  label: string;
  gap_before: number;
  gap_after: number;
  variance_before: number;
  variance_after: number;
}

export interface DiscrepancyResult {
  vehicle: string;
  recordings: string[];
  /** "lateral": a MacPherson corner model against the W_y curves (older results: absent). */
  workflow?: "vertical" | "lateral";
  band_hz?: [number, number] | null;
  base: { model: "linear" | "nonlinear" | "macpherson"; effects: string[]; without: string[]; condition?: string | null };
  where: DiscrepancyWhere[];
  gap_definition: string;
  gap_before: number;
  steps: DiscrepancyStep[];
  named_effects: string[];
  named_joints?: string[];
  removed_effects: string[];
  gap_after: number;
  gap_reduction_pct: number | null;
  variance_before: number;
  variance_after: number;
  verdict: "nothing_missing" | "explained" | "partly_explained" | "unexplained";
  message: string;
  stop_reason: string;
  where_after: DiscrepancyWhere[];
  features: DiscrepancyFeatureGap[];
  parameters: Record<string, { value: number; uncertainty: number; unit: string; note?: string | null }>;
  curves: Record<string, DiscrepancyCurveSet[]>;
  saved_model: string | null;
  saved_model_path: string | null;
  saved_model_reason: string | null;
  evaluations: number;
  elapsed_s: number;
}

export interface DiscrepancyRun {
  id: number;
  vehicle_id: number;
  job_id: number | null;
  request: Record<string, unknown>;
  status: "queued" | "running" | "done" | "failed" | "unknown";
  progress: number;
  message: string | null;
  error: string | null;
  result: DiscrepancyResult | null;
  created_at: string;
}
