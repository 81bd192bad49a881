// raddqn's fused training step: one lockstep tick of R runs, each run's whole move (act,
// step the floor, remember, learn, sync) done by one thread while that run's weights are hot
// in its core's cache. The Python reference is raddqn.agent.train.Trainer.tick; this file restates
// it move for move in `run_move` (paper Algorithm 1, eq. 1 and section II-B-4, Algorithm 2's
// per-move half) and the episode ends in `end_episode` (raddqn.agent.history, both algorithms'
// gates, epsilon); raddqn.agent.fused loads it through ctypes. Python draws the random streams and
// retires finished runs between calls.
//
// Guarantees (tested in tests/test_fused.py):
// - a run's numbers depend only on its own state: every run is computed by one thread with
//   its own scratch, every sum runs in a fixed order whatever the batch or the thread count;
// - a matrix product's element sums its terms in index order by fused multiply-adds, the same
//   for any number of rows and any tile, so computing a row alone or among others gives the
//   same bits (the lazy target values below rely on it);
// - every rounding is written here: the compiler may not fuse a multiply and an add on its
//   own (-ffp-contract=off), and each fused multiply-add the step does is an explicit `fma`
//   or `vfma`. The bits then do not depend on the vector width or on the compiler's tuning:
//   GCC's tuning for AMD Zen (-march=native there) keeps a multiply and an add apart in a loop
//   with one accumulator (`avoid-fma-max-bits`), which once made a one-row tile round
//   otherwise than the others, so that a run changed with its checkpoints (a checkpoint
//   computes the pending target values in another grouping of rows).
//
// Built by raddqn.agent.fused with `-O3 -march=native -ffp-contract=off -fopenmp -fno-math-errno`
// (no -ffast-math: IEEE arithmetic; -fno-math-errno only lets sqrt vectorise).

#include <algorithm>
#include <array>
#include <utility>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include <omp.h>
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#elif defined(__ARM_NEON)
#include <arm_neon.h>
#endif

namespace {

// floats per vector: the register's width, or RADDQN_VW (tests build other widths: same bits)
#if !defined(RADDQN_VW) && defined(__AVX512F__)
#define RADDQN_VW 16
#elif !defined(RADDQN_VW) && defined(__AVX__)
#define RADDQN_VW 8
#elif !defined(RADDQN_VW)
#define RADDQN_VW 4
#endif
constexpr int VW = RADDQN_VW;
#ifndef RADDQN_NV
#define RADDQN_NV 2
#endif
#ifndef RADDQN_MR
#define RADDQN_MR 6
#endif
constexpr int NV = RADDQN_NV;  // vectors per tile row: a tile is MR x (NV * VW)
constexpr int NB = NV * VW;   // columns per tile
constexpr int MR = RADDQN_MR;  // rows per tile
#ifndef RADDQN_KC
#define RADDQN_KC 128
#endif
constexpr int KC = RADDQN_KC;  // depth per pass (a B panel of KC x NB stays in L1)
#ifndef RADDQN_MB
#define RADDQN_MB 10
#endif
constexpr int MB = RADDQN_MB * MR;  // rows of C per block (gemm's loops)
constexpr int GB = MB;  // rows of W1's gradient per block of the backward pass and its update
constexpr int NA = 8;         // actions (raddqn.world.core.ACTIONS)
constexpr int ROWS = 64;      // rows per block of a whole-memory target pass

typedef float vf __attribute__((vector_size(VW * 4)));

inline vf vload(const float* p) { vf x; std::memcpy(&x, p, sizeof x); return x; }
inline void vstore(float* p, vf x) { std::memcpy(p, &x, sizeof x); }

// a * b + c rounded once, the one rounding of every fused multiply-add below. With hardware
// FMA (x86-64 FMA3, AArch64) it is one instruction and its bits are the same on every such
// machine; without it a multiply and an add (rounded twice: other bits, as the machine
// fingerprint's arithmetic field says, raddqn.agent.fingerprint).
#if defined(__FMA__) || defined(__ARM_FEATURE_FMA)
#define RADDQN_HW_FMA 1
inline float fma(float a, float b, float c) { return __builtin_fmaf(a, b, c); }
inline double fma(double a, double b, double c) { return __builtin_fma(a, b, c); }
#else
#define RADDQN_HW_FMA 0
inline float fma(float a, float b, float c) { return a * b + c; }
inline double fma(double a, double b, double c) { return a * b + c; }
#endif

// c + a * b per lane, rounded once (the matrix products' one operation): the instruction for
// the vector width, or per lane where none applies (the same bits, slower)
inline vf vfma(float a, vf b, vf c) {
#if RADDQN_HW_FMA && RADDQN_VW == 16 && defined(__AVX512F__)
  return (vf)_mm512_fmadd_ps(_mm512_set1_ps(a), (__m512)b, (__m512)c);
#elif RADDQN_HW_FMA && RADDQN_VW == 8 && defined(__FMA__)
  return (vf)_mm256_fmadd_ps(_mm256_set1_ps(a), (__m256)b, (__m256)c);
#elif RADDQN_HW_FMA && RADDQN_VW == 4 && defined(__FMA__)
  return (vf)_mm_fmadd_ps(_mm_set1_ps(a), (__m128)b, (__m128)c);
#elif RADDQN_HW_FMA && RADDQN_VW == 4 && defined(__ARM_NEON)
  return (vf)vfmaq_n_f32((float32x4_t)c, (float32x4_t)b, a);
#elif RADDQN_HW_FMA
  for (int q = 0; q < VW; q++) c[q] = __builtin_fmaf(a, b[q], c[q]);
  return c;
#else
  return c + a * b;
#endif
}

// One tile: C[0:R, 0:W*VW] (+)= A[0:R, 0:kc] B[0:kc, 0:W*VW]; A(i, p) = A[i * ars + p * acs];
// B row-major (ldb), W vectors readable; only `cols` columns of C are written.
template <int R, int W>
void tile(int kc, const float* A, long ars, long acs, const float* B, long ldb, float* C,
          long ldc, bool acc, int cols) {
  vf c[R][W];
  for (int i = 0; i < R; i++)
    for (int j = 0; j < W; j++) {
      if (acc) {
        if (cols == W * VW) {
          c[i][j] = vload(C + i * ldc + j * VW);
        } else {
          float t[VW] = {};
          for (int q = 0; q < VW; q++)
            if (j * VW + q < cols) t[q] = C[i * ldc + j * VW + q];
          c[i][j] = vload(t);
        }
      } else {
        c[i][j] = vf{};
      }
    }
  for (int p = 0; p < kc; p++) {
    vf b[W];
    for (int j = 0; j < W; j++) b[j] = vload(B + p * ldb + j * VW);
    for (int i = 0; i < R; i++) {
      const float a = A[i * ars + p * acs];
      for (int j = 0; j < W; j++) c[i][j] = vfma(a, b[j], c[i][j]);
    }
  }
  for (int i = 0; i < R; i++)
    for (int j = 0; j < W; j++) {
      if (cols == W * VW) {
        vstore(C + i * ldc + j * VW, c[i][j]);
      } else {
        float t[VW];
        vstore(t, c[i][j]);
        for (int q = 0; q < VW; q++)
          if (j * VW + q < cols) C[i * ldc + j * VW + q] = t[q];
      }
    }
}

using TileFn = void (*)(int, const float*, long, long, const float*, long, float*, long, bool,
                        int);
template <int W, int... R>
constexpr auto tiles(std::integer_sequence<int, R...>) {
  return std::array<TileFn, sizeof...(R)>{tile<R + 1, W>...};
}
// TILES[w - 1][r - 1]: a tile of r rows (up to MR + 1: a last row joins the block before it)
// and w vectors (a narrow last column block takes fewer)
template <int... W>
constexpr auto tile_table(std::integer_sequence<int, W...>) {
  return std::array<std::array<TileFn, MR + 1>, sizeof...(W)>{
      tiles<W + 1>(std::make_integer_sequence<int, MR + 1>{})...};
}
constexpr auto TILES = tile_table(std::make_integer_sequence<int, NV>{});

// Memory that is read next, asked for a few cache lines after each tile of a product, so that
// it arrives while the product computes: on a big floor the first layer's weights, their Adam
// moments and each next depth slab of B come from memory, and asking for a whole slab at once
// (as this file did) stalls the tiles behind the requests (a 31 x 16,000 by 16,000 x 200
// product ran at 46.5 GFLOP/s on one thread, 65.2 with the requests spread:
// benchmarks/bench_products.py). No bit changes. An Ahead with no floats asks for nothing.
struct Ahead {
  const float* at[3] = {nullptr, nullptr, nullptr};  // up to three streams of `floats` each
  long floats = 0;
  bool write = false;  // the lines will be written (Adam's), not only read
  long done = 0;       // lines asked for so far, of each stream
  long per_tile = 0;   // lines to ask for after each tile
  // spread the lines over `tiles` tiles
  void spread(long tiles) { per_tile = (lines() + tiles - 1) / std::max(tiles, 1L); }
  long lines() const { return (floats + 15) / 16; }
  void ask() {
    for (long e = std::min(lines(), done + per_tile); done < e; done++)
      for (const float* a : at) {
        if (!a) continue;
        if (write) __builtin_prefetch(a + done * 16, 1, 3);
        else __builtin_prefetch(a + done * 16, 0, 3);
      }
  }
};

// C (m x n, ldc) = A (m x k, strides ars, acs) B (k x n, ldb). Each C element sums its k terms
// in order p = 0, 1, ..., whatever m and the tiling. `pack` holds KC x NB floats; `ahead`, if
// given, is asked for over the product's tiles (what the caller reads next).
//
// The loops: depth slabs of KC rows of B outermost, then blocks of MB rows of C, then column
// blocks, then row tiles. B is read slab by slab in address order (a slab, KC contiguous rows,
// stays in L2 while every column block reads its part), and a block's rows of C are written
// while in cache: on a big floor the first layer's weights (D x H1) and their gradient (the
// same shape) are far larger than L2, and a column block at a time read or wrote them a strip
// of NB floats out of each row of H1. The order changes no bit: every element's terms still go in
// order p, one fused multiply-add each, and a partial sum leaves its register only as a float.
void gemm(int m, int n, int k, const float* A, long ars, long acs, const float* B, long ldb,
          float* C, long ldc, float* pack, Ahead* ahead = nullptr) {
  // tiles per slab (about: a last row may join the tile before it)
  const long slab_tiles = (long)((n + NB - 1) / NB) * ((m + MR - 1) / MR);
  if (ahead) ahead->spread(slab_tiles * ((k + KC - 1) / KC));
  for (int p0 = 0; p0 < k; p0 += KC) {
    const int kc = std::min(KC, k - p0);
    Ahead slab;  // the next depth slab of B, KC whole rows
    if (p0 + KC < k) {
      slab.at[0] = B + (long)(p0 + KC) * ldb;
      slab.floats = (long)(std::min(k, p0 + 2 * KC) - p0 - KC) * ldb;
      slab.spread(slab_tiles);
    }
    const int narrow = n % NB;  // the last column block's width when it is narrow, else 0
    if (narrow) {  // a zero-padded copy of this slab of its columns
      const int j0 = n - narrow;
      for (int p = 0; p < kc; p++)
        for (int q = 0; q < NB; q++)
          pack[p * NB + q] = q < narrow ? B[(p0 + p) * ldb + j0 + q] : 0.f;
    }
    for (int b0 = 0; b0 < m; b0 += MB) {
      const int b1 = std::min(m, b0 + MB);
      for (int j0 = 0; j0 < n; j0 += NB) {
        const int cols = std::min(NB, n - j0);
        const float* Bp = cols < NB ? pack : B + p0 * ldb + j0;
        const long ldbj = cols < NB ? NB : ldb;
        const int w = (cols + VW - 1) / VW;  // vectors this column block needs
        // ask for what the next block reads or writes here while this one computes
        for (int i = b1; i < std::min(m, b1 + MB); i++) __builtin_prefetch(C + i * ldc + j0, 1);
        for (int i0 = b0, r; i0 < b1; i0 += r) {
          r = b1 - i0 == MR + 1 ? MR + 1 : std::min(MR, b1 - i0);
          TILES[w - 1][r - 1](kc, A + i0 * ars + p0 * acs, ars, acs, Bp, ldbj,
                              C + i0 * ldc + j0, ldc, p0 > 0, cols);
          if (ahead) ahead->ask();
          slab.ask();
        }
      }
    }
  }
}

}  // namespace

extern "C" {

// Everything one tick reads and writes; raddqn.agent.fused fills it (same field order, ctypes).
// Per-run arrays have a leading run axis of R lanes, contiguous.
struct Batch {
  // sizes
  int64_t R, D, H1, H2, C, M, B, T, NLOG, threads;
  int64_t psize[6];  // floats per run of each parameter tensor (raddqn.agent.qnet.MLP.shapes)
  int64_t key64, noise, peek_release, max_moves, episodes, win_history_clean;
  // observation "planes" (raddqn.world.core.PLANES): the offset of the visited plane in an
  // observation, which adds 1 on each visited cell; -1: no such plane ("sources")
  int64_t visited_at;
  int64_t pr_min_episodes, pr_window, improv_min_episodes, improv_min_wins, improv_last_wins,
      improv_exclude_last;
  // log columns (raddqn.agent.hyper.LOG_COLUMN)
  int64_t c_return, c_disc_return, c_type[3], c_loss_sum, c_loss_count, c_sync_regular,
      c_sync_fast, c_sync_slow;
  // hyperparameters
  double gamma, slope, lr, beta1, beta2, adam_eps, sync_every, slowness, eps_min, eps_decay,
      pr_threshold;
  int64_t c_steps, c_win, c_epsilon;
  // this call: ticks k0 .. k_end-1 of the chunk (k_end: T, or where a move budget ends the
  // runs); the replay fill, its write slot and Adam's step count before tick k0 (the same for
  // every lane: each moves once a tick)
  int64_t k0, k_end, count0, ptr0;
  double step0;
  // the floors (raddqn.world.core.GridBatch)
  const int64_t* nbr;        // (C, 8) target cell of each move, clamped
  const bool* open_moves;    // (R, C, 8)
  const float* reward_table; // (R, C)
  const int64_t* exit;       // (R,)
  const int64_t* start;      // (R,)
  const float* base_obs;     // (R, D)
  int64_t* pos;              // (R,)
  bool* visited;             // (R, C)
  int64_t* moves;            // (R,)
  bool* mask;                // (R, 8)
  // networks: online, target, Adam's moments
  float* P[6];
  float* PT[6];
  float* m1[6];
  float* m2[6];
  // replay memory
  float* S;    // (R, M, D)
  float* S2;   // (R, M, D)
  float* ARQ;  // (R, M, 4): action, reward, discount, q_next_max (NaN: not computed yet)
  // per-run state
  float* obs;          // (R, D)
  float* prev_r;       // (R,)
  bool* first;         // (R,)
  double* eps;         // (R,)
  bool* allowed;       // (R,) Algorithm 1's gate
  const int64_t* expl; // (R,) 0 vanilla, 1 restricted, 2 partial
  const double* t_u;   // (T, R)
  const double* t_v;   // (T, R)
  const float* t_noise;  // (T, R, D) or null
  const void* t_keys;    // (T, R, M) int32 or int64
  int32_t* code_buf;     // (T, R)
  int64_t* unsynced;     // (R,)
  const bool* improv;    // (R,)
  double* sync_F;        // (R,) Algorithm 2's gates (raddqn.agent.sync.improvised_gates)
  bool* fast_ok;
  bool* slow_ok;
  double* acc;   // (R, NLOG) this episode's sums
  double* disc;  // (R,)
  double* logs;  // (R, episodes, NLOG)
  bool* bad;     // (R,) a loss became NaN or infinite
  // the win history (raddqn.agent.history.WinHistory)
  int64_t* ep;
  int64_t* entries;
  int64_t* wins;
  bool* win_hist;       // (R, pr_window)
  double* win_steps;    // (R, improv_last_wins)
  double* steps_hist;   // (R, improv_exclude_last)
  double* steps_total;
  double* rwf;
  double* rwf_best;
  bool* rwf_new_max;
  // a new floor each episode (raddqn.agent.episode_floors): null where no lane changes floor.
  // new_floor: the lanes that do; such a lane stops at each episode end that does not end its
  // run, with pend set and lane_k the next tick to move at, so that Python copies the next
  // floor's tables into the lane's (in place); the next call resets the lane on it first and
  // goes on from tick lane_k (where every lane starts when lane_k is null: k0)
  const bool* new_floor;  // (R,)
  bool* pend;             // (R,) stopped at an episode end, its reset pending
  int64_t* lane_k;        // (R,) the tick each lane starts this call at (k0 .. k_end)
  double* prof;  // (R, N_PHASES) seconds per phase, accumulated; null: not timed
};

int64_t raddqn_batch_size() { return sizeof(Batch); }

// Batch's fields in order (X-macro), so that raddqn.agent.fused checks its ctypes mirror field
// by field: name, offset and size of each (raddqn_batch_layout).
#define RADDQN_BATCH_FIELDS(X)                                                                \
  X(R) X(D) X(H1) X(H2) X(C) X(M) X(B) X(T) X(NLOG) X(threads) X(psize) X(key64) X(noise)      \
  X(peek_release) X(max_moves) X(episodes) X(win_history_clean) X(visited_at)                 \
  X(pr_min_episodes) X(pr_window) X(improv_min_episodes) X(improv_min_wins) X(improv_last_wins) \
  X(improv_exclude_last) X(c_return) X(c_disc_return) X(c_type) X(c_loss_sum) X(c_loss_count)  \
  X(c_sync_regular) X(c_sync_fast) X(c_sync_slow) X(gamma) X(slope) X(lr) X(beta1) X(beta2)    \
  X(adam_eps) X(sync_every) X(slowness) X(eps_min) X(eps_decay) X(pr_threshold) X(c_steps)     \
  X(c_win) X(c_epsilon) X(k0) X(k_end) X(count0) X(ptr0) X(step0) X(nbr) X(open_moves) X(reward_table)  \
  X(exit) X(start) X(base_obs) X(pos) X(visited) X(moves) X(mask) X(P) X(PT) X(m1) X(m2) X(S)  \
  X(S2) X(ARQ) X(obs) X(prev_r) X(first) X(eps) X(allowed) X(expl) X(t_u) X(t_v) X(t_noise)    \
  X(t_keys) X(code_buf) X(unsynced) X(improv) X(sync_F) X(fast_ok) X(slow_ok) X(acc) X(disc)   \
  X(logs) X(bad) X(ep) X(entries) X(wins) X(win_hist) X(win_steps) X(steps_hist)               \
  X(steps_total) X(rwf) X(rwf_best) X(rwf_new_max) X(new_floor) X(pend) X(lane_k) X(prof)

// The field names, comma-separated, in order.
const char* raddqn_batch_fields() {
#define RADDQN_NAME(f) #f ","
  return RADDQN_BATCH_FIELDS(RADDQN_NAME);
#undef RADDQN_NAME
}

// Writes offsetof and sizeof of each field (in the order of raddqn_batch_fields) into
// out[2 i] and out[2 i + 1]; out holds 2 * n entries; returns the number of fields (nothing
// is written when n is smaller).
int64_t raddqn_batch_layout(int64_t* out, int64_t n) {
  int64_t count = 0;
#define RADDQN_COUNT(f) count++;
  RADDQN_BATCH_FIELDS(RADDQN_COUNT)
#undef RADDQN_COUNT
  if (n < count) return count;
  int64_t i = 0;
#define RADDQN_LAYOUT(f)                                        \
  out[i++] = static_cast<int64_t>(offsetof(Batch, f));          \
  out[i++] = static_cast<int64_t>(sizeof(Batch::f));
  RADDQN_BATCH_FIELDS(RADDQN_LAYOUT)
#undef RADDQN_LAYOUT
  return count;
}

// What this build computes with (raddqn.agent.fused.build_info): floats per vector, and whether a
// fused multiply-add is one instruction (1) or a multiply and an add (0).
int64_t raddqn_vector_width() { return VW; }
int64_t raddqn_hardware_fma() { return RADDQN_HW_FMA; }

}  // extern "C"

namespace {

enum Slot { S_ACTION = 0, S_REWARD = 1, S_DISCOUNT = 2, S_QNEXT = 3, S_FIELDS = 4 };

// The phases of a move, timed when Batch.prof is set (raddqn.agent.fused.PHASES, same order).
enum Phase { T_FORWARD, T_ACT, T_TARGET, T_BACKWARD, T_ADAM, T_SYNC, T_EPISODE, N_PHASES };

struct Clock {
  double* out;
  std::chrono::steady_clock::time_point t;
  explicit Clock(double* o) : out(o) { if (out) t = std::chrono::steady_clock::now(); }
  void lap(Phase p) {
    if (!out) return;
    const auto now = std::chrono::steady_clock::now();
    out[p] += std::chrono::duration<double>(now - t).count();
    t = now;
  }
};

struct Net {
  const float *W1, *b1, *W2, *b2, *W3, *b3;
};

// A forward pass's input, pre-activations and outputs, for up to `rows` rows.
struct Pass {
  std::vector<float> x, z1, h1, z2, h2, q;
};

// Per-thread buffers, sized for the batch's shapes: the online pass (acting input and
// minibatch, kept for the backward pass) and the target pass are separate.
struct Scratch {
  Pass on, tg;
  std::vector<float> dq, dz2, dz1, dz1t, dz2t, w3t, pack, g[6];
  std::vector<int> idx, rows;
  void fit(const Batch& b) {
    const long rmax = std::max<long>(b.B + 1, ROWS);
    auto grow = [](std::vector<float>& v, size_t n) { if (v.size() < n) v.assign(n, 0.f); };
    for (Pass* f : {&on, &tg}) {
      grow(f->x, rmax * b.D);
      grow(f->z1, rmax * b.H1); grow(f->h1, rmax * b.H1);
      grow(f->z2, rmax * b.H2); grow(f->h2, rmax * b.H2);
      grow(f->q, rmax * NA);
    }
    grow(dq, rmax * NA);
    grow(dz2, rmax * b.H2); grow(dz1, rmax * b.H1); grow(dz1t, rmax * b.H1);
    grow(dz2t, b.H1 * b.H2); grow(w3t, b.H2 * NA);
    grow(pack, std::max<long>({b.D, b.H1, b.H2, rmax}) * NB);
    for (int t = 0; t < 6; t++) {
      if ((int64_t)g[t].size() != b.psize[t]) g[t].assign(b.psize[t], 0.f);  // padding stays 0
    }
    if ((long)idx.size() < b.B) idx.resize(b.B);
    if ((long)rows.size() < b.M) rows.resize(b.M);
  }
};

Net net_of(float* const* P, int64_t lane, const Batch& b) {
  return {P[0] + lane * b.psize[0], P[1] + lane * b.psize[1], P[2] + lane * b.psize[2],
          P[3] + lane * b.psize[3], P[4] + lane * b.psize[4], P[5] + lane * b.psize[5]};
}

inline float leaky(float z, float slope) { return z > 0.f ? z : z * slope; }

// One layer of m rows: z = x W + b (x rows of `in` floats), and h = LeakyReLU(z) when h is set.
void layer(int m, int in, int out, const float* x, const float* W, const float* bias, float* z,
           float* h, float slope, float* pack) {
  gemm(m, out, in, x, in, 1, W, out, z, out, pack);
  for (int i = 0; i < m; i++)
    for (int j = 0; j < out; j++) {
      float& zi = z[i * out + j];
      zi += bias[j];
      if (h) h[i * out + j] = leaky(zi, slope);
    }
}

// Q values of the m rows of f.x (row i at f.x + i * D) into f.q, pre-activations kept.
void forward(const Net& n, const Batch& b, int m, Pass& f, float* pack) {
  const float slope = (float)b.slope;
  layer(m, b.D, b.H1, f.x.data(), n.W1, n.b1, f.z1.data(), f.h1.data(), slope, pack);
  layer(m, b.H1, b.H2, f.h1.data(), n.W2, n.b2, f.z2.data(), f.h2.data(), slope, pack);
  layer(m, b.H2, NA, f.h2.data(), n.W3, n.b3, f.q.data(), nullptr, slope, pack);
}

// max_a' Q(row, a') as torch's amax: NaN if any value is NaN.
inline float qmax(const float* q) {
  float v = q[0];
  for (int a = 1; a < NA; a++) {
    if (std::isnan(q[a]) || q[a] > v) v = q[a];
    if (std::isnan(v)) return v;
  }
  return v;
}

// The target network's max_a' Q(s'_i, a') of the memory slots `slots` (S2 rows) into ARQ.
void target_values(const Batch& b, int64_t lane, const int* slots, int n, Scratch& s) {
  const Net t = net_of(b.PT, lane, b);
  const float* S2 = b.S2 + lane * b.M * b.D;
  float* ARQ = b.ARQ + lane * b.M * S_FIELDS;
  for (int r0 = 0; r0 < n; r0 += ROWS) {
    const int m = std::min(ROWS, n - r0);
    for (int i = 0; i < m; i++)
      std::memcpy(s.tg.x.data() + i * b.D, S2 + (long)slots[r0 + i] * b.D, b.D * sizeof(float));
    forward(t, b, m, s.tg, s.pack.data());
    for (int i = 0; i < m; i++) ARQ[slots[r0 + i] * S_FIELDS + S_QNEXT] = qmax(&s.tg.q[i * NA]);
  }
}

// raddqn.agent.replay.sample_minibatch: the B slots below `count` with the largest keys, largest
// first (the keys of a run's draw are distinct).
template <typename K>
void sample(const K* keys, int count, int B, int* out) {
  // a min-heap of (key, slot) of the B largest so far
  std::vector<std::pair<K, int>> heap;
  heap.reserve(B);
  auto cmp = [](const std::pair<K, int>& a, const std::pair<K, int>& b) { return a.first > b.first; };
  for (int i = 0; i < count; i++) {
    if ((int)heap.size() < B) {
      heap.emplace_back(keys[i], i);
      std::push_heap(heap.begin(), heap.end(), cmp);
    } else if (keys[i] > heap.front().first) {
      std::pop_heap(heap.begin(), heap.end(), cmp);
      heap.back() = {keys[i], i};
      std::push_heap(heap.begin(), heap.end(), cmp);
    }
  }
  std::sort(heap.begin(), heap.end(), [](auto& a, auto& b) { return a.first > b.first; });
  for (int j = 0; j < B; j++) out[j] = heap[j].second;
}

// PyTorch's Adam update (torch._fused_adam_, no weight decay) at one step count.
struct Adam {
  float step_size, inv_bc2_sqrt, w1, beta2, w2, eps;
  Adam(const Batch& b, double step) {
    const double bc1 = 1 - std::pow(b.beta1, step), bc2 = 1 - std::pow(b.beta2, step);
    step_size = (float)(b.lr / bc1);
    inv_bc2_sqrt = (float)(1 / std::sqrt(bc2));
    w1 = (float)(1 - b.beta1);
    beta2 = (float)b.beta2;
    w2 = (float)(1 - b.beta2);
    eps = (float)b.adam_eps;
  }
  // n parameters p with gradients g and moments m, v
  void operator()(float* __restrict p, const float* __restrict g, float* __restrict m,
                  float* __restrict v, long n) const {
    for (long i = 0; i < n; i++) {
      const float gi = g[i];
      const float mi = fma(w1, gi - m[i], m[i]);
      const float vi = fma(beta2, v[i], w2 * gi * gi);
      m[i] = mi;
      v[i] = vi;
      // PyTorch divides by sqrt(bc2); a multiplication here (the divider is Adam's bottleneck)
      p[i] -= step_size * mi / fma(std::sqrt(vi), inv_bc2_sqrt, eps);
    }
  }
};

void transpose(const float* a, int rows, int cols, float* out) {
  for (int i = 0; i < rows; i++)
    for (int j = 0; j < cols; j++) out[j * rows + i] = a[i * cols + j];
}

void col_sum(const float* a, int rows, int cols, float* out) {
  for (int j = 0; j < cols; j++) out[j] = 0.f;
  for (int i = 0; i < rows; i++)
    for (int j = 0; j < cols; j++) out[j] += a[i * cols + j];
}

// What one tick shares across lanes.
struct Tick {
  int64_t k, count, ptr;  // chunk index, replay fill after this move, this move's slot
  bool learn;
  double step;  // Adam's step count after this move's update
};

// The visited plane of observation "planes" (raddqn.world.core.GridBatch.observe: after the
// agent's 1, it adds 1 on each visited cell; adding its 0 elsewhere changes no bits).
inline void add_visited(const Batch& b, const bool* vis, float* obs) {
  if (b.visited_at < 0) return;
  float* plane = obs + b.visited_at;
  for (int64_t c = 0; c < b.C; c++)
    if (vis[c]) plane[c] += 1.f;
}

// One run's move (raddqn.agent.train.Trainer.tick, steps 1 to 5); returns whether the episode ended.
bool run_move(const Batch& b, const Tick& tk, int64_t lane, Scratch& s, Clock& clock,
              bool& won_out) {
  const int D = b.D, H1 = b.H1, H2 = b.H2, M = b.M, B = b.B;
  const int64_t R = b.R, k = tk.k, p = tk.ptr;
  const int count = (int)tk.count;  // after this move is stored
  const float slope = (float)b.slope;
  const Net net = net_of(b.P, lane, b);
  float* S = b.S + lane * M * D;
  float* S2 = b.S2 + lane * M * D;
  float* ARQ = b.ARQ + lane * M * S_FIELDS;
  float* obs = b.obs + lane * D;
  double* acc = b.acc + lane * b.NLOG;

  // the minibatch of this move (it may hold this move's own slot p)
  int* idx = s.idx.data();
  if (tk.learn) {
    const long off = (k * R + lane) * M;
    if (b.key64) sample(static_cast<const int64_t*>(b.t_keys) + off, count, B, idx);
    else sample(static_cast<const int32_t*>(b.t_keys) + off, count, B, idx);
  }
  std::memcpy(S + p * D, obs, D * sizeof(float));
  // one forward pass: row 0 the acting input, rows 1..B the minibatch (same weights)
  const int m = tk.learn ? B + 1 : 1;
  Pass& f = s.on;
  std::memcpy(f.x.data(), obs, D * sizeof(float));
  for (int j = 0; j < m - 1; j++)
    std::memcpy(f.x.data() + (j + 1) * D, S + (long)idx[j] * D, D * sizeof(float));
  forward(net, b, m, f, s.pack.data());
  clock.lap(T_FORWARD);

  // 1. act (Algorithm 1; raddqn.agent.exploration.choose_action)
  const int64_t pos = b.pos[lane];
  const bool* mk = b.mask + lane * NA;
  const float* q = f.q.data();
  int greedy = -1, n_valid = 0;
  for (int a = 0; a < NA; a++) {
    if (!mk[a]) continue;
    n_valid++;
    if (greedy < 0 || q[a] > q[greedy] || (std::isnan(q[a]) && !std::isnan(q[greedy])))
      greedy = a;
  }
  const double u = b.t_u[k * R + lane], v = b.t_v[k * R + lane];
  int64_t pick = std::min<int64_t>((int64_t)(v * n_valid), n_valid - 1);
  int rand_a = 0;
  for (int a = 0, seen = 0; a < NA; a++) {
    seen += mk[a];
    if (seen <= pick) rand_a = a + 1;
  }
  const float* rew = b.reward_table + lane * b.C;
  const bool explore = u < b.eps[lane];
  const float pr = b.prev_r[lane];
  const bool worse = b.peek_release ? rew[b.nbr[pos * NA + rand_a]] < pr
                                    : rew[b.nbr[pos * NA + greedy]] > pr;
  const bool convert = explore && !b.first[lane] && worse && b.allowed[lane];
  const int action = explore && !convert ? rand_a : greedy;
  const int atype = (int)convert * 2 + (int)!explore;

  // 2. move (raddqn.world.core.GridBatch.step), observe, remember
  const int64_t cell = b.nbr[pos * NA + action];
  bool* vis = b.visited + lane * b.C;
  b.pos[lane] = cell;
  vis[cell] = true;
  const int64_t moves = ++b.moves[lane];
  const bool* open = b.open_moves + (lane * b.C + cell) * NA;
  bool* mask_out = b.mask + lane * NA;
  bool any = false;
  for (int a = 0; a < NA; a++) {
    mask_out[a] = open[a] && !vis[b.nbr[cell * NA + a]];
    any |= mask_out[a];
  }
  const float r = rew[cell];
  const bool won = cell == b.exit[lane];
  const bool fail = !won && (moves > b.max_moves || !any);
  float* s2 = S2 + p * D;
  const float* base = b.base_obs + lane * D;
  if (b.noise) {
    const float* nz = b.t_noise + (k * R + lane) * D;
    for (int i = 0; i < D; i++) s2[i] = base[i] + nz[i];
  } else {
    std::memcpy(s2, base, D * sizeof(float));
  }
  s2[cell] += 1.f;
  add_visited(b, vis, s2);
  float* slot = ARQ + p * S_FIELDS;
  slot[S_ACTION] = (float)action;
  slot[S_REWARD] = r;
  slot[S_DISCOUNT] = won ? 0.f : (float)b.gamma;
  slot[S_QNEXT] = NAN;  // computed when first needed (the target network is the same until then)
  b.code_buf[k * R + lane] = (int32_t)(cell * 4 + atype);
  b.unsynced[lane] += 1;
  clock.lap(T_ACT);

  // 3. learn: the MSE gradient of eq. 1 on the minibatch (raddqn.agent.qnet.mse_grad), then Adam
  float loss = 0.f;
  if (tk.learn) {
    // the minibatch's slots still waiting for their target value (the slots are distinct),
    // in one pass; a slot not drawn before the next sync is never computed
    int n_stale = 0;
    for (int j = 0; j < B; j++)
      if (std::isnan(ARQ[idx[j] * S_FIELDS + S_QNEXT])) s.rows[n_stale++] = idx[j];
    if (n_stale) target_values(b, lane, s.rows.data(), n_stale, s);
    clock.lap(T_TARGET);
    float* dq = s.dq.data();
    std::fill(dq, dq + B * NA, 0.f);
    const float scale = (float)(2.0 / B);
    float sum = 0.f;
    for (int j = 0; j < B; j++) {
      const float* sl = ARQ + idx[j] * S_FIELDS;
      const float y = fma(sl[S_DISCOUNT], sl[S_QNEXT], sl[S_REWARD]);  // eq. 1
      const int a = (int)sl[S_ACTION];
      const float diff = f.q[(j + 1) * NA + a] - y;
      sum = fma(diff, diff, sum);
      dq[j * NA + a] = scale * diff;
    }
    loss = sum / B;
    const float* h1 = f.h1.data() + H1;  // minibatch rows (row 0 was the acting input)
    const float* h2 = f.h2.data() + H2;
    const float* z1 = f.z1.data() + H1;
    const float* z2 = f.z2.data() + H2;
    const float* x = f.x.data() + D;
    float* pack = s.pack.data();
    // the gradient (section II-B-4's network, by hand as raddqn.agent.qnet.mse_grad), then Adam
    const Adam adam(b, tk.step);
    float* P[6];
    float* m1[6];
    float* m2[6];
    for (int t = 0; t < 6; t++) {
      P[t] = b.P[t] + lane * b.psize[t];
      m1[t] = b.m1[t] + lane * b.psize[t];
      m2[t] = b.m2[t] + lane * b.psize[t];
    }
    auto update = [&](int t) { adam(P[t], s.g[t].data(), m1[t], m2[t], b.psize[t]); };
    transpose(net.W3, H2, NA, s.w3t.data());
    gemm(H2, NA, B, h2, 1, H2, dq, NA, s.g[4].data(), NA, pack);
    col_sum(dq, B, NA, s.g[5].data());
    gemm(B, H2, NA, dq, NA, 1, s.w3t.data(), H2, s.dz2.data(), H2, pack);
    for (int i = 0; i < B * H2; i++) if (!(z2[i] > 0.f)) s.dz2[i] *= slope;
    gemm(H1, H2, B, h1, 1, H1, s.dz2.data(), H2, s.g[2].data(), H2, pack);
    col_sum(s.dz2.data(), B, H2, s.g[3].data());
    // dz1 = dz2 W2^T, computed as its transpose W2 dz2^T (a small transpose, not W2's)
    transpose(s.dz2.data(), B, H2, s.dz2t.data());
    gemm(H1, B, H2, net.W2, H2, 1, s.dz2t.data(), B, s.dz1t.data(), B, pack);
    for (int i = 0; i < B; i++)
      for (int j = 0; j < H1; j++) {
        const float d = s.dz1t[j * B + i];
        s.dz1[i * H1 + j] = z1[i * H1 + j] > 0.f ? d : d * slope;
      }
    col_sum(s.dz1.data(), B, H1, s.g[1].data());
    clock.lap(T_BACKWARD);
    for (int t = 1; t < 6; t++) update(t);  // every parameter, once every use is done
    clock.lap(T_ADAM);
    // W1's gradient (D x H1, the big one on a big floor) a block of GB rows at a time, each
    // block's Adam update while the block is in cache: the gradient is never written out
    // whole. Every element gets the same operations as a whole-matrix product and update
    // would give it (no use of W1 is left in this move: the acting row was computed above).
    for (int r0 = 0; r0 < D; r0 += GB) {
      const int rows = std::min<int>(GB, D - r0);
      // while this block's gradient computes, the next block's weights and moments come in
      Ahead next;
      next.write = true;
      if (r0 + GB < D) {
        const long at = (long)(r0 + GB) * H1;
        next.at[0] = P[0] + at;
        next.at[1] = m1[0] + at;
        next.at[2] = m2[0] + at;
        next.floats = (long)std::min<int>(GB, D - r0 - GB) * H1;
      }
      gemm(rows, H1, B, x + r0, 1, D, s.dz1.data(), H1, s.g[0].data(), H1, pack, &next);
      clock.lap(T_BACKWARD);
      adam(P[0] + (long)r0 * H1, s.g[0].data(), m1[0] + (long)r0 * H1, m2[0] + (long)r0 * H1,
           (long)rows * H1);
      clock.lap(T_ADAM);
    }

    // 4. sync (Algorithm 2's per-move half, raddqn.agent.sync.sync_now), after every learning step
    const int64_t un = b.unsynced[lane];
    bool regular = false, fast = false, slow = false;
    if (b.improv && b.improv[lane]) {
      const double F = b.sync_F[lane];
      fast = b.fast_ok[lane] && (double)un > F;
      slow = b.slow_ok[lane] && !fast && (double)un > b.slowness * F;
    } else {
      regular = un % (int64_t)b.sync_every == 0;
    }
    if (regular || fast || slow) {
      for (int t = 0; t < 6; t++)
        std::memcpy(b.PT[t] + lane * b.psize[t], b.P[t] + lane * b.psize[t],
                    b.psize[t] * sizeof(float));
      // every slot's target value is now to be computed with the new target network, when
      // first drawn (the network stays the same until then, and a row computed alone or
      // among others has the same bits): the reference computes them all here, eagerly, and
      // a sync every few moves (Algorithm 2's fast updates) then paid a whole-memory pass
      for (int i = 0; i < count; i++) ARQ[i * S_FIELDS + S_QNEXT] = NAN;
      b.unsynced[lane] = 0;
      acc[b.c_sync_regular] += regular;
      acc[b.c_sync_fast] += fast;
      acc[b.c_sync_slow] += slow;
    }
    clock.lap(T_SYNC);
  }

  // 5. bookkeeping (raddqn.agent.train.Trainer.tick; episode ends are Python's)
  const double rr = r;
  acc[b.c_return] += rr;
  acc[b.c_disc_return] = fma(b.disc[lane], rr, acc[b.c_disc_return]);
  acc[b.c_type[atype]] += 1.0;
  if (tk.learn) {
    acc[b.c_loss_sum] += (double)loss;
    acc[b.c_loss_count] += 1.0;
  }
  b.disc[lane] *= b.gamma;
  b.prev_r[lane] = r;
  const bool end = won || fail;
  b.first[lane] = end;
  won_out = won;
  std::memcpy(obs, s2, D * sizeof(float));
  return end;
}

// --- episode ends (raddqn.agent.train.Trainer._end_episodes, raddqn.agent.history, Algorithm 1's gate,
// Algorithm 2's gates, the epsilon schedule), for one lane

// R, the win fraction of Algorithms 1 and 2 (raddqn.agent.history): wins over entries (at least 1)
inline double win_fraction(int64_t wins, int64_t entries) {
  return (double)wins / (double)std::max<int64_t>(entries, 1);
}

template <typename T>
void push(T* hist, int64_t n, T value) {  // raddqn.agent.history._push: oldest first
  for (int64_t i = 0; i + 1 < n; i++) hist[i] = hist[i + 1];
  hist[n - 1] = value;
}

struct History {  // one lane's view of raddqn.agent.history.WinHistory
  const Batch& b;
  int64_t lane;
  int64_t& entries() const { return b.entries[lane]; }
  int64_t& wins() const { return b.wins[lane]; }
  double fraction() const { return win_fraction(wins(), entries()); }
  void append_fraction(double v) const {  // raddqn.agent.history._append_fraction
    b.rwf[lane] = v;
    b.rwf_new_max[lane] = v > b.rwf_best[lane];
    b.rwf_best[lane] = std::max(b.rwf_best[lane], v);
  }
  void append_outcome(bool won, double steps) const {  // raddqn.agent.history._append_outcome
    entries() += 1;
    wins() += won;
    push(b.win_hist + lane * b.pr_window, b.pr_window, won);
    push(b.steps_hist + lane * b.improv_exclude_last, b.improv_exclude_last, steps);
    if (won) push(b.win_steps + lane * b.improv_last_wins, b.improv_last_wins, steps);
    b.steps_total[lane] += steps;
  }
};

double mean(const double* x, int64_t n) {
  double t = 0;
  for (int64_t i = 0; i < n; i++) t += x[i];
  return t / (double)n;
}

// raddqn.agent.exploration.conversion_allowed
bool conversion_allowed(const Batch& b, int64_t lane) {
  int64_t w = 0;
  for (int64_t i = 0; i < b.pr_window; i++) w += b.win_hist[lane * b.pr_window + i];
  const bool gate = b.ep[lane] > b.pr_min_episodes &&
                    (float)w / (float)b.pr_window > (float)b.pr_threshold;
  const int64_t e = b.expl[lane];
  return e == 1 || (e == 2 && gate);
}

// Algorithm 2's period F (raddqn.agent.sync.period): 600 - 600 * R in the release's order, a product
// and then a difference, each rounded (not 600 * (1 - R), which rounds otherwise where F is a
// whole number; -ffp-contract=off keeps the two roundings apart)
inline double period(double win_fraction, double sync_every) {
  return sync_every - sync_every * win_fraction;
}

// raddqn.agent.sync.improvised_gates (S_f not compounded)
void improvised_gates(const Batch& b, int64_t lane) {
  const bool active = b.improv[lane] && b.ep[lane] > b.improv_min_episodes;
  const int64_t entries = b.entries[lane], wins = b.wins[lane];
  const double R = win_fraction(wins, entries);
  b.sync_F[lane] = period(R, b.sync_every);
  const bool go = active && b.rwf[lane] < 1;
  const double last_wins = mean(b.win_steps + lane * b.improv_last_wins, b.improv_last_wins);
  double recent = 0;
  for (int64_t i = 0; i < b.improv_exclude_last; i++)
    recent += b.steps_hist[lane * b.improv_exclude_last + i];
  const double older = (b.steps_total[lane] - recent) /
                       (double)std::max<int64_t>(entries - b.improv_exclude_last, 1);
  const bool few = go && wins < b.improv_min_wins, many = go && wins > b.improv_min_wins;
  b.fast_ok[lane] = (few || (many && last_wins < older)) && b.rwf_new_max[lane];
  b.slow_ok[lane] = few || many;
}

// raddqn.world.core.GridBatch.reset and observe for one lane (no noise on an episode's first
// observation)
void reset_lane(const Batch& b, int64_t lane) {
  const int64_t start = b.start[lane];
  b.pos[lane] = start;
  b.moves[lane] = 0;
  bool* vis = b.visited + lane * b.C;
  std::fill(vis, vis + b.C, false);
  vis[start] = true;
  const bool* open = b.open_moves + (lane * b.C + start) * NA;
  for (int a = 0; a < NA; a++) b.mask[lane * NA + a] = open[a] && !vis[b.nbr[start * NA + a]];
  float* obs = b.obs + lane * b.D;
  std::memcpy(obs, b.base_obs + lane * b.D, b.D * sizeof(float));
  obs[start] += 1.f;
  add_visited(b, vis, obs);
}

enum EpisodeEnd { GO_ON = 0, DONE = 1, NEW_FLOOR = 2 };

// One lane's episode end: DONE where the run is done (all episodes, or a bad loss), NEW_FLOOR
// where the lane changes floor before its reset (Python's, between calls), else GO_ON.
EpisodeEnd end_episode(const Batch& b, int64_t lane, bool won) {
  double* acc = b.acc + lane * b.NLOG;
  const double steps = (double)b.moves[lane];
  acc[b.c_steps] = steps;
  acc[b.c_win] = won;
  acc[b.c_epsilon] = b.eps[lane];
  if (!std::isfinite(acc[b.c_loss_sum])) b.bad[lane] = true;
  const int64_t row = std::min(b.ep[lane], b.episodes - 1);
  std::memcpy(b.logs + (lane * b.episodes + row) * b.NLOG, acc, b.NLOG * sizeof(double));
  // raddqn.agent.history.record_episodes
  const History h{b, lane};
  b.ep[lane] += 1;
  if (b.win_history_clean) {
    h.append_outcome(won, steps);
    h.append_fraction(h.fraction());
  } else {
    const bool twice = won && steps == (double)(b.max_moves + 1);  // a win, then a failure
    if (won) h.append_fraction(h.fraction());  // a win: the fraction before it
    h.append_outcome(won, steps);
    if (twice) h.append_outcome(false, steps);
    if (!won || twice) h.append_fraction(h.fraction());  // a failure: the fraction after it
  }
  if (b.eps[lane] > b.eps_min) b.eps[lane] -= b.eps_decay;  // raddqn.agent.exploration.next_epsilon
  b.allowed[lane] = conversion_allowed(b, lane);
  if (b.improv[lane]) improvised_gates(b, lane);
  std::fill(acc, acc + b.NLOG, 0.0);
  b.disc[lane] = 1.0;
  b.prev_r[lane] = 0.f;
  const bool done = b.ep[lane] >= b.episodes || b.bad[lane];
  if (!done && b.new_floor && b.new_floor[lane]) return NEW_FLOOR;
  reset_lane(b, lane);
  return done ? DONE : GO_ON;
}

// One lane through ticks lane_k (or k0) .. k_end-1 of the chunk, or until its run is done, or
// (a lane that changes floor each episode) until an episode end.
void run_lane(const Batch& b, int64_t lane, Scratch& s) {
  Clock clock(b.prof ? b.prof + lane * N_PHASES : nullptr);
  if (b.pend && b.pend[lane]) {  // its new floor is in place: the reset, as end_episode's
    reset_lane(b, lane);
    b.pend[lane] = false;
  }
  if (b.ep[lane] >= b.episodes || b.bad[lane]) return;
  const int64_t from = b.lane_k ? b.lane_k[lane] : b.k0;
  Tick tk{0, b.count0, b.ptr0, false, b.step0};
  for (int64_t k = b.k0; k < b.k_end; k++) {
    tk.k = k;
    tk.count = std::min<int64_t>(tk.count + 1, b.M);
    tk.learn = tk.count > b.B;
    if (tk.learn) tk.step += 1;
    if (k >= from) {  // (the ticks before: moved in an earlier call of this chunk)
      bool won = false;
      const bool ended = run_move(b, tk, lane, s, clock, won);
      if (ended) {
        const EpisodeEnd e = end_episode(b, lane, won);
        clock.lap(T_EPISODE);
        if (e == DONE) break;
        if (e == NEW_FLOOR) {
          b.pend[lane] = true;
          b.lane_k[lane] = k + 1;
          return;
        }
      }
    }
    tk.ptr = (tk.ptr + 1) % b.M;
  }
  if (b.lane_k) b.lane_k[lane] = b.k_end;
}

}  // namespace

extern "C" {

// Every lane through the rest of the chunk (ticks k0 .. T-1), each on one thread.
void raddqn_run(const Batch* bp) {
  const Batch& b = *bp;
#pragma omp parallel num_threads((int)b.threads)
  {
    static thread_local Scratch s;
    s.fit(b);
#pragma omp for schedule(dynamic, 1)
    for (int64_t lane = 0; lane < b.R; lane++) run_lane(b, lane, s);
  }
}

// Algorithm 2's period of each of n win fractions wins[i] / entries[i] (max 1), as the trainer
// computes it at an episode end, for tests against the release's (tests/test_sync.py).
void raddqn_periods(int64_t n, const int64_t* wins, const int64_t* entries, double sync_every,
                    double* out) {
  for (int64_t i = 0; i < n; i++)
    out[i] = period(win_fraction(wins[i], entries[i]), sync_every);
}

// C (m x n) = A (m x k) B (k x n), all row-major: the step's matrix product, for tests that a
// row's bits do not depend on the rows computed with it (tests/test_fused.py).
void raddqn_gemm(int64_t m, int64_t n, int64_t k, const float* A, const float* B, float* C) {
  std::vector<float> pack(std::max<int64_t>(k, 1) * NB);
  gemm((int)m, (int)n, (int)k, A, k, 1, B, n, C, n, pack.data());
}

// Fill every target value still pending (before a checkpoint: the state then holds no NaN
// marker, and resuming computes nothing twice).
void raddqn_resolve(const Batch* bp) {
  const Batch& b = *bp;
#pragma omp parallel num_threads((int)b.threads)
  {
    static thread_local Scratch s;
    s.fit(b);
#pragma omp for schedule(dynamic, 1)
    for (int64_t lane = 0; lane < b.R; lane++) {
      const float* ARQ = b.ARQ + lane * b.M * S_FIELDS;
      int n = 0;
      for (int i = 0; i < b.count0; i++)
        if (std::isnan(ARQ[i * S_FIELDS + S_QNEXT])) s.rows[n++] = i;
      target_values(b, lane, s.rows.data(), n, s);
    }
  }
}

}  // extern "C"
