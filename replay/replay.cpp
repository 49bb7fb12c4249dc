// run_replay: checks the trace against the config, replays frames in parallel (deterministic:
// results are gathered per frame and merged in frame order), fills the report.
#include "replay.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <mutex>
#include <thread>

#include "analytic.h"
#include "engine.h"
#include "rdram_channel.h"
#include "image.h"
#include "render_core.h"
#include "output_file.h"
#include "parallel_for.h"
#include "stall_causes.h"
#include "status.h"
#include "trace_volume.h"

namespace volmem::replay {

namespace {

void describe_level(Fidelity f, const pb::MemoryConfig& c, const ChosenModels& models, pb::ReplayReport* r) {
  for (const ModelRow* m : models.rows) r->add_models(std::string(m->name) + ": " + m->description);
  r->add_models("banks, generations, rotation and the residency rule (MODEL.md §4-§5)");
  r->add_models("RDRAM channel: latency, sustained bandwidth, outstanding requests (MODEL.md §5)");
  r->add_models("pipelines with a barrier per work unit, stall attribution by cause (MODEL.md §2-§3)");
  r->add_models("hazard detection by slot content (MODEL.md §4)");
  if (c.cache().blocking()) r->add_models("blocking cache writes (MODEL.md §6)");
  if (f == Fidelity::kSubcube) {
    r->add_models("each work unit's distinct sub-cubes resolved at the step of their first read (MODEL.md §8)");
    r->add_models("post-cache hits and read-port contention estimated per work unit from the sample step (MODEL.md §8 S2-S3)");
    r->add_dropped("exact post-cache contents (hits are an estimate; more than one entry counts as one)");
    r->add_dropped("exact per-cycle read-port arbitration");
    r->add_dropped("sub-cube reads after a work unit's first read of each (slot checks and hazards only at first reads)");
    r->add_dropped("image (no voxel data)");
  } else {
    r->add_models("every sample's 8 voxel reads, post-cache hits, exact read-port arbitration");
    if (f == Fidelity::kData) {
      r->add_models("voxel values delivered by the modelled banks and post-caches; resampling, shading, "
                    "compositing from them; comparison with the reference image");
    } else {
      r->add_dropped("voxel values and the image (timing only; hazards are still counted)");
    }
  }
}

// Subcube level: where a frame's work units and Need(w) came from (MODEL.md §8 S1), and if not from the
// recorded Need lists, why (the report's subcube_need says it).
enum class NeedSource : uint8_t {
  kStream,          // the config needs the stream (demand fetch, segments): the lists were not looked at
  kRecorded,        // the recorded Need lists
  kBeforeFormat12,  // the file predates the lists
  kNoSummary,       // the frame has no FRAME_INFO summary, whose units the lists index
  kSegmentSummary,  // its summary is cut for segments, the lists for slices
  kNoLists,         // a 1.2 file whose writer left the lists out
  kCount
};

// Reads frame f's recorded Need lists into ft when they can stand for its sub-cube stream; else says why
// not, without reading the SUBCUBE chunk where the answer is known beforehand (the caller then reads the
// stream through read_frame: the chunk is read and checked once).
NeedSource read_recorded_need(const TraceReader& trace, uint32_t f, FrameTrace& ft) {
  if (trace.header().format_minor() < 2) return NeedSource::kBeforeFormat12;  // 1.2: Need lists (FORMAT.md §3)
  const pb::FrameInfo info = trace.read_frame_info(f);  // a small chunk: the stream's is the cost saved
  if (!info.has_summary()) return NeedSource::kNoSummary;
  if (info.summary().segment_rows() != 0) return NeedSource::kSegmentSummary;
  return trace.read_frame_need_lists(f, ft) ? NeedSource::kRecorded : NeedSource::kNoLists;
}

// The report's subcube_need for a replay whose frames' sources are counted in `count`.
std::string describe_need_sources(const uint32_t (&count)[size_t(NeedSource::kCount)], uint32_t frames,
                                  const std::string& need_from_stream) {
  auto n = [&](NeedSource s) { return count[size_t(s)]; };
  if (n(NeedSource::kRecorded) == frames) return "recorded";
  const std::string prefix = "computed from the sub-cube stream: ";
  if (!need_from_stream.empty()) return prefix + need_from_stream;
  if (n(NeedSource::kBeforeFormat12) == frames) return prefix + "the trace has no Need lists (recorded before format 1.2)";
  std::string why;
  auto add = [&](NeedSource s, const char* what) {
    if (n(s) == 0) return;
    why += (why.empty() ? "" : "; ") +
           (n(s) == frames ? std::string("the trace has") : std::to_string(n(s)) + " of " + std::to_string(frames) + " frames have") +
           what;
  };
  add(NeedSource::kNoLists, " no Need lists (the writer left them out)");
  add(NeedSource::kNoSummary, " no FRAME_INFO summary (the Need lists' work units are its units)");
  add(NeedSource::kSegmentSummary, " a FRAME_INFO summary cut for segments (the Need lists are cut for slices)");
  return prefix + why;
}

struct FrameJob {
  FrameResult result;
  NeedSource need = NeedSource::kStream;
  bool need_recorded() const { return need == NeedSource::kRecorded; }
  std::exception_ptr error;
  bool done = false;
  float background[3] = {0, 0, 0};  // the trace's background colour, for the PNGs
};

// |reference - replayed| per colour channel, opaque, scaled so that the largest error of the frame
// (max_abs_error, over all four channels) is white: a one-level error is as visible as a wrong
// sub-cube. A NaN or infinite channel shows as full error, as compare_images counts it.
Image difference_image(const Image& reference, const Image& replayed, double max_abs_error) {
  Image out = make_image(reference.width, reference.height);
  const double scale = max_abs_error > 0 ? 1.0 / max_abs_error : 0;
  for (size_t p = 0; p < out.rgba.size() / 4; ++p) {
    for (int c = 0; c < 3; ++c) {
      double e = std::fabs(double(reference.rgba[p * 4 + c]) - double(replayed.rgba[p * 4 + c]));
      if (!std::isfinite(e)) e = max_abs_error;
      out.rgba[p * 4 + c] = float(std::min(1.0, e * scale));
    }
    out.rgba[p * 4 + 3] = 1;
  }
  return out;
}

std::string frame_file(const std::string& dir, uint32_t frame, const char* ext) {
  return frame_file_path(dir, frame, ext);
}

// How `cores` threads share the frames (MODEL.md §10.2). At the voxel level a frame can use two
// threads (the cycle loop and its sample generator), but the generator carries only a quarter to a
// third of the work, so whole frames in parallel are faster whenever there are enough of them to
// occupy every core (measured: paper scene, 2 frames, 2 threads: 1.06e9 instructions on the busier
// frame thread against 1.34e9 on the cycle-loop thread of a pair); a generator thread is added
// only for cores that frames alone would leave idle.
struct ThreadPlan {
  unsigned frame_workers = 1;   // frames replayed at once
  bool generate_ahead = false;  // each with a generator thread
};
ThreadPlan plan_threads(unsigned cores, uint32_t frames, EngineLevel level, ReplayOptions::Ahead ahead) {
  ThreadPlan p;
  frames = std::max(frames, 1u);
  const bool voxel = level == EngineLevel::kTiming || level == EngineLevel::kData;
  p.generate_ahead = voxel && (ahead == ReplayOptions::Ahead::kOn ||
                               (ahead == ReplayOptions::Ahead::kAuto && cores >= 2 * frames));
  p.frame_workers = std::max(1u, std::min<unsigned>(p.generate_ahead ? cores / 2 : cores, frames));
  return p;
}

}  // namespace

void add_frame_stats(pb::FrameStats* total, const pb::FrameStats& f) {
  total->set_samples(total->samples() + f.samples());
  total->set_cycles(total->cycles() + f.cycles());
  add_stalls(total->mutable_stall_cycles(), f.stall_cycles());
  total->set_frame_seconds(total->frame_seconds() + f.frame_seconds());
  total->set_hazards(total->hazards() + f.hazards());
  total->set_main_cache_reads(total->main_cache_reads() + f.main_cache_reads());
  total->set_post_cache_hits(total->post_cache_hits() + f.post_cache_hits());
  total->set_rdram_bytes(total->rdram_bytes() + f.rdram_bytes());
  total->set_subcube_fills(total->subcube_fills() + f.subcube_fills());
  total->set_bank_rotations(total->bank_rotations() + f.bank_rotations());
  total->set_ideal_cycles(total->ideal_cycles() + f.ideal_cycles());
  total->set_subcubes_touched(total->subcubes_touched() + f.subcubes_touched());
  total->set_max_unit_reads(std::max(total->max_unit_reads(), f.max_unit_reads()));
}

// Scanlines of the trace's tallest slice: the largest grid height its frames' FRAME_INFO give (small
// chunks, every frame's whatever --frames selects, so a frame's figures do not depend on the range); 0
// when a frame gives none (a renderer that records no slice geometry).
static uint32_t tallest_slice_rows(const TraceReader& trace) {
  uint32_t tallest = 0;
  for (uint32_t f = 0; f < trace.frame_count(); ++f) {
    const uint32_t rows = trace.read_frame_info(f, /*with_summary=*/false, /*segment_rows=*/0).geometry().grid_height();
    if (rows == 0) return 0;
    tallest = std::max(tallest, rows);
  }
  return tallest;
}

void fill_common_report_fields(const TraceReader& trace, const pb::MemoryConfig& config, pb::ReplayReport* r) {
  r->set_tool_version(VOLMEM_VERSION);
  r->set_trace(trace.path());
  r->set_config_name(config.name());
  *r->mutable_config() = config;
  const pb::VolumeRef& v = trace.header().volume();
  const uint32_t dims[3] = {v.dim_x(), v.dim_y(), v.dim_z()};
  *r->mutable_sram() = sram_cost(config, dims);
  pb::ChannelReport* m = r->mutable_memory();
  m->set_saturated_bandwidth_mbs(measured_saturated_bandwidth_mbs(config));
  const ChannelTiming ch = channel_timing(config);
  const double access = config.rdram().row_hit_ns() > 0 ? config.rdram().row_miss_ns() : config.rdram().request_latency_ns();
  m->set_isolated_fill_cycles(ticks_to_cycles_ceil(Ticks(ns_to_ticks(access, config.clock_mhz())) + ch.xfer_ticks) +
                              ch.store_cycles);
  if (config.prefetch().mode() == pb::PrefetchConfig::NONE)
    m->set_bank_filling("none (demand fetch)");
  else if (config.prefetch().lead() == pb::PrefetchConfig::FIXED_UNITS)
    m->set_bank_filling("fixed: " + std::to_string(config.prefetch().lookahead_slices()) + " work units ahead, the rotation closes the open bank");
  else
    m->set_bank_filling("bank-space: following work units go into the writable bank until it is full");
}

pb::ReplayReport run_replay(const TraceReader& trace, const pb::MemoryConfig& requested, const ReplayOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  validate_memory_config(requested, requested.name().empty() ? "memory config" : "memory config " + requested.name());
  const pb::TraceHeader& h = trace.header();
  const std::string& path = trace.path();
  trace.require_intact();  // replaying part of a recording would silently report a different scene
  // Segments at least as tall as the trace's tallest slice are its slices (MODEL.md §1, §4): the replay
  // is the slice replay in every level (work units, bank, Need lists); the report echoes the config asked for.
  pb::MemoryConfig config = requested;
  if (requested.segment_rows() > 0)
    config.set_segment_rows(effective_segment_rows(requested.segment_rows(), tallest_slice_rows(trace)));
  auto fill_common = [&](pb::ReplayReport* r) {
    fill_common_report_fields(trace, config, r);
    *r->mutable_config() = requested;
  };
  if (options.fidelity == Fidelity::kAnalytic) {
    if (options.profile)
      throw Error(path, "--profile", "not available at fidelity analytic (it estimates frame totals, not a "
                                     "timeline of work units); use timing, data or subcube");
    pb::ReplayReport r = estimate_analytic(trace, config, options);
    fill_common(&r);
    return r;
  }
  // The trace must match the machine the config describes.
  const uint32_t trace_n = h.renderer().subcube_edge();
  if (trace_n != config.subcube_edge())
    throw Error(path, "header", "the trace was recorded with sub-cube edge n = " + std::to_string(trace_n) +
                                    " but the config has subcube_edge " + std::to_string(config.subcube_edge()));
  GridInfo grid;
  grid.n = config.subcube_edge();
  grid.dims[0] = h.volume().dim_x();
  grid.dims[1] = h.volume().dim_y();
  grid.dims[2] = h.volume().dim_z();
  for (int a = 0; a < 3; ++a) {
    if (grid.dims[a] < 2) throw Error(path, "header", "volume dimensions missing or below 2");
    grid.grid[a] = (grid.dims[a] + grid.n - 1) / grid.n;
  }
  const bool subcube_level = options.fidelity == Fidelity::kSubcube;
  const bool data = options.fidelity == Fidelity::kData;
  StreamSelection sel;
  sel.voxels = !subcube_level;
  sel.subcubes = subcube_level || config.prefetch().mode() == pb::PrefetchConfig::ORACLE;
  auto has_level = [&](const char* l) {
    for (const std::string& s : h.levels()) if (s == l) return true;
    return h.levels().empty();
  };
  if (sel.voxels && !has_level("voxel"))
    throw Error(path, "header", std::string("fidelity ") + fidelity_name(options.fidelity) + " needs the voxel stream, which this trace lacks");
  if (sel.subcubes && !has_level("subcube"))
    throw Error(path, "header", "this replay needs the sub-cube stream, which this trace lacks");

  std::unique_ptr<VolumeSource> owned_volume;
  std::unique_ptr<DirectoryLock> image_dir_lock;
  std::string volume_identity = std::string("not checked: fidelity ") + fidelity_name(options.fidelity) +
                                " does not read the volume";
  const VolumeSource* volume = options.volume;
  std::string volume_spec = "given by the caller", volume_origin = "the caller";
  if (data) {
    if (!volume) {
      RecordedVolume opened = open_recorded_volume(h.volume(), path, options.volume_spec);
      owned_volume = std::move(opened.source);
      volume = owned_volume.get();
      volume_spec = opened.spec;
      volume_origin = opened.origin;
    }
    const VolumeInfo& vi = volume->info();
    for (int a = 0; a < 3; ++a)
      if (vi.dims[a] != grid.dims[a])
        throw Error(path, "header", "the volume " + volume_spec + " (from " + volume_origin + ") is " + std::to_string(vi.dims[0]) + "x" +
                                        std::to_string(vi.dims[1]) + "x" + std::to_string(vi.dims[2]) +
                                        " but the trace was recorded from " + std::to_string(grid.dims[0]) + "x" +
                                        std::to_string(grid.dims[1]) + "x" + std::to_string(grid.dims[2]));
    // The volume must be the one recorded: same dimensions is not enough (a changed file would render and
    // compare silently wrong data). Old traces carry no hash (0): accepted, and the report says so.
    const uint64_t recorded = h.volume().content_hash();
    char hex[80];
    if (recorded == 0) {
      volume_identity = "not checked: the trace records no volume content hash (recorded before volume hashing)";
    } else {
      const uint64_t now = volume_content_hash(*volume);
      std::snprintf(hex, sizeof hex, "content hash %016llx, recorded %016llx", (unsigned long long)now,
                    (unsigned long long)recorded);
      if (now != recorded && !options.allow_volume_mismatch)
        throw Error(path, "header volume", "the volume " + volume_spec + " (from " + volume_origin +
                                               ") is not the one recorded (" + hex +
                                               "): the file changed since the recording; re-record the trace, or "
                                               "pass --allow-volume-mismatch to replay it anyway");
      volume_identity = now == recorded ? std::string("checked: ") + hex
                                        : std::string("MISMATCH allowed by --allow-volume-mismatch: ") + hex;
    }
    if (h.renderer().shadows() && config.segment_rows() > 0)
      throw Error(path, "header", "data mode cannot re-render a shadowed trace in segment order (set segment_rows 0)");
    if (!options.image_dir.empty()) {
      image_dir_lock = std::make_unique<DirectoryLock>(options.image_dir);  // one writer of these frames
    }
  }

  // The sub-cube level reads each frame's recorded Need lists (format 1.2) instead of decoding the sub-cube
  // stream when they can stand for it: work units are whole slices (the lists are cut for slices) and a
  // prefetcher settles each sub-cube at its first read (demand fetch replays every row touch).
  std::string need_from_stream;  // why not, when not
  if (config.segment_rows() > 0)
    need_from_stream = "segment_rows is " + std::to_string(config.segment_rows()) + " (the recorded Need lists are cut for slices)";
  else if (config.prefetch().mode() == pb::PrefetchConfig::NONE)
    need_from_stream = "demand fetch (prefetch NONE) replays every row touch";
  const bool try_need = subcube_level && need_from_stream.empty();

  const FrameRange range = resolve_frame_range(options.frames, trace.frame_count(), path);
  const uint32_t first = range.first;
  const uint32_t frames = range.end - range.first;

  const uint64_t bank = effective_bank_size_voxels(config, grid.dims);
  const uint64_t n3 = uint64_t(grid.n) * grid.n * grid.n;
  MemoryParams mp;
  mp.banks = config.cache().banks();
  mp.slots = uint32_t(bank / n3);
  mp.prefetch = config.prefetch().mode() != pb::PrefetchConfig::NONE;
  mp.channel = channel_timing(config);
  mp.blocking = config.cache().blocking();
  if (uint64_t(mp.slots) * mp.banks >= (uint64_t{1} << 32))
    throw Error("memory config", "field cache.bank_size_voxels", "banks too large to model (" + std::to_string(bank) + " voxels per bank)");
  const ChosenModels models = choose_models(config, grid, !subcube_level);
  const EngineLevel level = data ? EngineLevel::kData : subcube_level ? EngineLevel::kSubcube : EngineLevel::kTiming;

  const unsigned cores = options.threads ? options.threads : std::max(1u, std::thread::hardware_concurrency());
  const ThreadPlan plan = plan_threads(cores, frames, level, options.generate_ahead);
  const unsigned threads = plan.frame_workers;

  // Data fidelity: the volume's voxels as the RDRAM stores them, read once for every frame (a
  // procedural volume is evaluated once, not once per frame), slabs of z on the run's threads. A
  // volume above options.volume_copy_voxels (512^3, 256 MiB) is not copied: each frame reads the
  // sub-cubes it needs (MODEL.md §10.3), so a 2048^3 walk-through never materialises 16 GiB.
  std::vector<uint16_t> voxels;
  if (data && uint64_t(grid.dims[0]) * grid.dims[1] * grid.dims[2] <= options.volume_copy_voxels) {
    const uint32_t dx = grid.dims[0], dy = grid.dims[1], dz = grid.dims[2];
    voxels.resize(size_t(dx) * dy * dz);
    const uint32_t slab = std::max<uint32_t>(1, std::min<uint32_t>(dz, uint32_t((uint64_t{1} << 20) / (uint64_t(dx) * dy) + 1)));
    parallel_for((dz + slab - 1) / slab, cores, [&](size_t i) {
      const uint32_t z0 = uint32_t(i) * slab, sz = std::min(slab, dz - z0);
      volume->read_box(0, 0, z0, dx, dy, sz, &voxels[size_t(z0) * dx * dy]);
    });
  }

  std::vector<FrameJob> jobs(frames);
  std::atomic<uint64_t> samples_done{0};
  std::atomic<uint32_t> frames_done{0};
  std::mutex mu;
  std::condition_variable cv;

  // A frame's failure is kept with the frame, so the error reported is the first failing frame's
  // whatever the thread timing.
  auto replay_frame = [&](size_t i) {
    FrameJob& job = jobs[i];
    const uint32_t f = first + uint32_t(i);
    try {
      FrameTrace ft;
      if (try_need) job.need = read_recorded_need(trace, f, ft);
      if (!job.need_recorded()) trace.read_frame_into(f, sel, ft);
      FrameSetup s;
      s.frame = &ft;
      s.grid = grid;
      s.mem = mp;
      s.units = job.need_recorded() ? make_work_units_from_summary(ft) : make_work_units(ft, config.segment_rows());
      s.pipelines = config.pipelines();
      s.ports = config.read_ports_per_unit();
      s.post_entries = config.post_cache().entries();  // the sub-cube level estimates their hits
      s.fixed_lead = config.prefetch().lead() == pb::PrefetchConfig::FIXED_UNITS;
      s.lookahead = config.prefetch().lookahead_slices();
      s.miss_restart = ns_to_cycles(config.prefetch().miss_restart_ns(), config.clock_mhz());
      s.blocking = config.cache().blocking();
      std::unique_ptr<IPrefetcher> prefetcher = models.make_prefetcher(grid, ft.info.geometry());
      s.prefetcher = prefetcher.get();
      std::unique_ptr<IRdram> rdram = models.make_rdram(config);
      s.rdram = rdram.get();
      s.fill_bytes_all_units = fill_bytes_per_unit(config) * 8;
      s.clock_mhz = config.clock_mhz();
      std::optional<render::RenderSetup> rs;
      if (data) {
        rs.emplace(render::RenderSetup::from_trace(h, ft.info.geometry()));
        s.voxels = voxels.empty() ? nullptr : voxels.data();
        s.volume = volume;
        s.render = &*rs;
      }
      s.profile = options.profile;
      s.generate_ahead = plan.generate_ahead;
      s.exact_data_values = options.exact_data_values;
      job.result = run_frame(s, level, models.mapper(), models.post_cache());
      if (options.profile && config.segment_rows() == 0)  // work units are whole slices: no segment
        for (pb::WorkUnitProfile& e : *job.result.stats.mutable_profile()->mutable_units()) e.clear_segment();
      if (data) {
        job.background[0] = float(h.renderer().background().x());
        job.background[1] = float(h.renderer().background().y());
        job.background[2] = float(h.renderer().background().z());
        if (!options.image_dir.empty()) {
          write_exact_image(frame_file(options.image_dir, f, "exact"), job.result.image);
          write_png(frame_file(options.image_dir, f, "png"), render::flatten_over(job.result.image, job.background));
        }
      }
      samples_done += ft.sample_count();
    } catch (...) {
      job.error = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(mu);
      job.done = true;
      ++frames_done;
    }
    cv.notify_all();
  };
  auto replay_all = [&] { parallel_for(frames, threads, replay_frame); };
  if (options.progress && threads > 1) {
    // The coordinating thread reports while the workers replay.
    std::thread workers(replay_all);
    std::unique_lock<std::mutex> lock(mu);
    while (frames_done < frames) {
      cv.wait_for(lock, std::chrono::milliseconds(250));
      Progress pr;
      pr.frames_done = frames_done;
      pr.frames_total = frames;
      pr.samples_done = samples_done;
      pr.elapsed_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
      lock.unlock();
      options.progress(pr);
      lock.lock();
    }
    lock.unlock();
    workers.join();
  } else {
    replay_all();
  }
  for (FrameJob& j : jobs)
    if (j.error) std::rethrow_exception(j.error);

  pb::ReplayReport r;
  fill_common(&r);
  r.set_fidelity(fidelity_name(options.fidelity));
  r.set_volume_identity(volume_identity);
  describe_level(options.fidelity, config, models, &r);
  if (subcube_level) {
    uint32_t count[size_t(NeedSource::kCount)] = {};
    for (const FrameJob& j : jobs) ++count[size_t(j.need)];
    r.set_subcube_need(describe_need_sources(count, frames, need_from_stream));
  }
  r.set_frame_first(first);
  r.set_frame_count(frames);
  pb::FrameStats* tot = r.mutable_totals();
  tot->mutable_stall_cycles();
  uint64_t total_pixels = 0, total_diff = 0;
  double max_err = 0, sq_weighted = 0;
  bool have_images = false;
  for (uint32_t i = 0; i < frames; ++i) {
    const FrameResult& fr = jobs[i].result;
    *r.add_frames() = fr.stats;
    add_frame_stats(tot, fr.stats);
    for (const pb::HazardEvent& e : fr.hazards)
      if (size_t(r.hazard_log_size()) < kHazardLog) *r.add_hazard_log() = e;
    if (data && trace.has_image(first + i)) {
      const Image ref = trace.read_image(first + i);
      const ImageDiff d = compare_images(ref, fr.image);
      pb::FrameImage* fi = r.mutable_image()->add_frames();
      fi->set_frame(first + i);
      pb::ImageComparison* cmp = fi->mutable_comparison();
      if (std::isfinite(d.psnr_db)) cmp->set_psnr_db(d.psnr_db);  // infinite: absent (JSON has no inf)
      cmp->set_max_abs_error(d.max_abs_error);
      cmp->set_differing_pixels(d.differing_pixels);
      cmp->set_pixels(d.pixels);
      cmp->set_identical(d.differing_pixels == 0);
      if (d.differing_pixels > 0 && !options.image_dir.empty()) {
        const float* bg = jobs[i].background;
        fi->set_reference_png(frame_file(options.image_dir, first + i, "reference.png"));
        fi->set_difference_png(frame_file(options.image_dir, first + i, "difference.png"));
        write_png(fi->reference_png(), render::flatten_over(ref, bg));
        write_png(fi->difference_png(), difference_image(ref, fr.image, d.max_abs_error));
      }
      total_pixels += d.pixels;
      total_diff += d.differing_pixels;
      max_err = std::max(max_err, d.max_abs_error);
      // PSNR over all frames from the pooled mean squared error (4 channels, peak 1)
      const double mse = std::isfinite(d.psnr_db) ? std::pow(10.0, -d.psnr_db / 10.0) : 0;
      sq_weighted += mse * double(d.pixels);
      have_images = true;
    }
  }
  r.set_hazards_not_logged(tot->hazards() - uint64_t(r.hazard_log_size()));
  tot->set_frame(first);
  tot->set_fps(tot->frame_seconds() > 0 ? frames / tot->frame_seconds() : 0);
  if (have_images) {
    pb::ImageReport* im = r.mutable_image();
    im->set_pixels(total_pixels);
    im->set_differing_pixels(total_diff);
    im->set_max_abs_error(max_err);
    im->set_identical(total_diff == 0);
    const double mse = total_pixels ? sq_weighted / double(total_pixels) : 0;
    if (mse > 0) im->set_psnr_db(-10.0 * std::log10(mse));  // absent when infinite (ImageComparison)
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  r.mutable_replay_speed()->set_wall_seconds(wall);
  r.mutable_replay_speed()->set_samples_per_second(wall > 0 ? double(tot->samples()) / wall : 0);
  r.mutable_replay_speed()->set_threads(plan.frame_workers * (plan.generate_ahead ? 2 : 1));
  return r;
}

}  // namespace volmem::replay
