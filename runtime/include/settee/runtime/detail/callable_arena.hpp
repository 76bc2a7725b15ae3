// settee/runtime/detail/callable_arena.hpp — contiguous storage for task closures.
//
// Design note
// -----------
// A replay calls every task's closure once. std::function per task would cost an allocation per
// emit and an indirection plus a heap pointer chase per call, scattered over the heap. Instead
// the builder placement-constructs each closure in large chunks, in emission order, and keeps a
// (thunk, payload) pair per task: one indirect call, payloads of consecutive tasks adjacent in
// memory. Chunks never move, so payload pointers stay valid when the arena is moved from the
// Graph into its CompiledGraph. Destructors run in reverse construction order, only for closure
// types that have a non-trivial one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace settee::runtime {
class TaskContext;
}

namespace settee::runtime::detail {

/// Calls the closure at `payload`.
using InvokeFn = void (*)(void* payload, TaskContext& ctx);

/// The thunk for closure type F: callable as f(ctx) or f().
template <class F>
void invoke_closure(void* payload, TaskContext& ctx) {
    F& f = *static_cast<F*>(payload);
    if constexpr (std::is_invocable_v<F&, TaskContext&>)
        f(ctx);
    else
        f();
}

/// Owns closures of arbitrary types. Single-threaded; move-only.
class CallableArena {
public:
    CallableArena() = default;
    CallableArena(const CallableArena&) = delete;
    CallableArena& operator=(const CallableArena&) = delete;
    CallableArena(CallableArena&& o) noexcept
        : chunks_(std::move(o.chunks_)), dtors_(std::move(o.dtors_)), cur_(o.cur_), end_(o.end_) {
        o.cur_ = o.end_ = nullptr;
    }
    CallableArena& operator=(CallableArena&& o) noexcept {
        if (this != &o) {
            clear();
            chunks_ = std::move(o.chunks_);
            dtors_ = std::move(o.dtors_);
            cur_ = std::exchange(o.cur_, nullptr);
            end_ = std::exchange(o.end_, nullptr);
        }
        return *this;
    }
    ~CallableArena() { clear(); }

    /// Move- or copy-constructs `f` in the arena; returns its address (stable until clear()).
    template <class F>
    void* emplace(F&& f) {
        using D = std::decay_t<F>;
        void* p = allocate(sizeof(D), alignof(D));
        ::new (p) D(std::forward<F>(f));
        if constexpr (!std::is_trivially_destructible_v<D>) {
            try {
                dtors_.push_back({[](void* q) noexcept { static_cast<D*>(q)->~D(); }, p});
            } catch (...) {
                static_cast<D*>(p)->~D();
                throw;
            }
        }
        return p;
    }

    /// Destroys every closure and frees the chunks.
    void clear() noexcept {
        for (auto it = dtors_.rbegin(); it != dtors_.rend(); ++it) it->fn(it->p);
        dtors_.clear();
        chunks_.clear();
        cur_ = end_ = nullptr;
    }

private:
    static constexpr std::size_t kChunk = 64 * 1024;
    static constexpr std::size_t kAlign = 64;

    struct Dtor {
        void (*fn)(void*) noexcept;
        void* p;
    };
    struct FreeChunk {
        void operator()(std::byte* p) const noexcept { ::operator delete(p, std::align_val_t{kAlign}); }
    };

    void* allocate(std::size_t size, std::size_t align) {
        if (align > kAlign) throw std::bad_alloc();
        std::size_t pad = (align - reinterpret_cast<std::uintptr_t>(cur_) % align) % align;
        if (cur_ == nullptr || static_cast<std::size_t>(end_ - cur_) < pad + size) {
            const std::size_t bytes = size > kChunk ? size : kChunk;
            chunks_.emplace_back(static_cast<std::byte*>(::operator new(bytes, std::align_val_t{kAlign})));
            cur_ = chunks_.back().get();
            end_ = cur_ + bytes;
            pad = 0;
        }
        void* p = cur_ + pad;
        cur_ += pad + size;
        return p;
    }

    std::vector<std::unique_ptr<std::byte, FreeChunk>> chunks_;
    std::vector<Dtor> dtors_;
    std::byte* cur_ = nullptr;
    std::byte* end_ = nullptr;
};

}  // namespace settee::runtime::detail
