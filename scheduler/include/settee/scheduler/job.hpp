// settee/scheduler/job.hpp — the unit of work every executor runs.
//
// A Job is intrusive: the submitter owns its storage (a stack frame, a slot in a compiled graph,
// a pooled frame) and embeds the Job in its own struct. Executors never allocate, copy or free
// jobs; they only link them into queues through `next` and call `fn` exactly once per submission.
// This is what lets a replayed task graph run without touching the heap.
#pragma once

namespace settee::scheduler {

/// One schedulable unit. `fn` is called exactly once per submit, on some worker (or inline by a
/// waiting thread), and must not throw: layers above capture exceptions themselves.
/// The submitter keeps the Job alive until `fn` has returned; `fn` may destroy or reuse its own
/// Job (the executor does not touch it after calling `fn`).
///
///   struct Hello : Job { Hello() { fn = [](Job&) noexcept { std::puts("hi"); }; } };
struct Job {
    using Fn = void (*)(Job& self) noexcept;

    Fn fn = nullptr;
    /// Executor-private link for intrusive queues. Do not touch while the job is submitted.
    Job* next = nullptr;
};

}  // namespace settee::scheduler
