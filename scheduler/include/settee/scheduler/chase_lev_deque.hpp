// settee/scheduler/chase_lev_deque.hpp — growable work-stealing deque, one owner, many thieves.
//
// Design note
// -----------
// Chase & Lev, "Dynamic Circular Work-Stealing Deque" (SPAA'05), with the C11 memory orderings
// of Le, Pop, Cohen & Zappa Nardelli, "Correct and Efficient Work-Stealing for Weak Memory
// Models" (PPoPP'13, fig. 1). The owner pushes and pops at `bottom_`; thieves take from `top_`
// with a CAS. Indices grow without bound (64-bit); the buffer is a power-of-two ring indexed
// modulo its capacity.
//
//      top_ (thieves CAS +1)            bottom_ (owner only)
//        v                                v
//   ... [ t | t+1 | ... | b-1 ] [free] ...
//
//  * Owner and thieves are separate types (Owner, Stealer) so a role cannot call the other's
//    operations by mistake. Fields are split by writer: `top_` and the thief count on one cache
//    line (thieves write them), `bottom_` and the buffer pointer on another (owner writes them).
//  * The one-element race: pop() decrements bottom, fences, reads top; if exactly one element is
//    left both sides CAS top, and exactly one wins.
//  * Growth: the owner copies [top, bottom) into a buffer twice as large and publishes it. A
//    thief that read the old buffer pointer reads the element at `t` from it; the copy has the
//    same element at `t`, and whichever copy it read, its CAS on top decides whether it got the
//    element. So a steal racing a growth never duplicates or loses an element (the hazard of
//    crossbeam CVE-2021-32810 was reading after the buffer could be freed, see next point).
//  * Reclamation: retired buffers are freed, not hoarded until destruction. A thief announces
//    itself in `thieves_` (seq_cst RMW) before it loads the buffer pointer and retracts after its
//    last buffer read. The owner, after publishing a new buffer (seq_cst store), frees retired
//    buffers whenever it reads `thieves_ == 0` (seq_cst load; checked on growth and on pop while
//    something is retired). Argument: a thief whose announcement is after that read in the
//    single total order S loads the buffer pointer after the owner's store, so it sees a new
//    buffer; a thief announced before it has retracted (the read saw 0), and its release
//    retraction makes its buffer reads happen-before the free. Under continuous stealing the
//    retired buffers (at most half the size of the live one, geometrically) wait for the next
//    quiet moment.
//  * Elements are copied through std::atomic<T> slots with relaxed loads and stores: a thief may
//    read a slot the owner is overwriting; the value is then discarded by its failed CAS, and
//    the atomic slot keeps that read free of data races.
//
//  * Fences: the store-load pair (owner: store bottom, load top; thief: load top, load bottom)
//    needs a full fence on both sides, which on x86 costs the owner ~20-40 cycles per pop. The
//    Fences policy can make it asymmetric (Ladan-Mozes, Lee & Vyukov, "Location-based memory
//    fences", SPAA'11; Morrison & Afek, "Fence-free work stealing on bounded TSO processors",
//    ASPLOS'14): the owner only stops the compiler and each steal attempt forces a barrier on
//    every running thread (Linux membarrier, Windows FlushProcessWriteBuffers). The argument:
//    at the moment that barrier hits the owner, either its bottom store is already visible
//    (the thief sees the smaller bottom), or its later top load sees at least the top the thief
//    read before the barrier (so the owner takes the last element only through the CAS). It
//    holds for one element per steal, so steals take one element.
//
//  * Batches leave through the owner (reserve_oldest). A thief cannot safely take k > 1
//    elements with one CAS top t -> t+k: between its read of bottom and its CAS the owner may
//    pop several elements without a CAS (its pops only CAS for the last one) down into
//    [t, t+k), and both would have them. The owner can: it knows bottom exactly (it is the
//    only writer) and its own pops are sequenced with the batch. reserve_oldest() claims
//    [t, t+k), k <= (b - t) / 2, with one CAS top t -> t+k and returns a Reservation; one
//    other thread later take()s it, copying the k elements out of the buffer itself (so the
//    owner touches neither the elements nor the receiver's memory), and ends it.
//    Exactly once: every index below top was claimed by exactly one successful CAS on top (a
//    thief's t -> t+1, the owner's last-element t -> t+1 or a reservation's t -> t+k; top only
//    grows, so no index is claimed twice), and the owner pops without a CAS only an index >=
//    the top it reads after its own reservation CAS, which that read sees (program order on
//    one variable). A reservation leaves at least k >= 1 elements, so the last-element race
//    and the fence argument above are unchanged: to a thief it is k successful steals in a row.
//    The reserved slots stay intact until take() ends the reservation (release store of
//    reserved_ = kNone): the owner overwrites a slot only when pushing one ring length past
//    it, and it measures the ring's room from top_cache_, which never exceeds the reserved
//    start while a reservation is open (reserved at t, when top_cache_ <= top <= t; refreshed
//    only in push_full(), as min(top, reserved_) with acquire loads); a buffer grown out of
//    meanwhile is retired and freed only once reserved_ reads kNone (acquire, in
//    try_reclaim()), so take() may read the buffer the reservation names. One reservation is
//    open at a time (reserve_oldest() returns an empty one until the last was taken). Used by
//    the pool to hand a hungry thief half of a long deque at once (work_stealing_pool.hpp).
//
//  * Poking the owner. A thief that wants the owner's attention (the pool's batch request) calls
//    Stealer::poke(); the owner's next push() then takes its cold path, which calls the hook the
//    owner installed with on_poke(). The push fast path tests `b >= push_limit_` instead of
//    `b - top_cache_ > mask` (the same test while push_limit_ = top_cache_ + capacity, one
//    load either way), and a poke stores kPoked (below every index), so a poke costs the owner
//    nothing until it happens. push_full() refreshes the limit with an exchange: a poke stored
//    before it is returned by it (and reported once), a poke after it makes the next push slow
//    again; the limit is never above top_cache_ + capacity, so the room argument is unchanged.
//
// Hazards: T must be trivially copyable and lock-free as std::atomic<T> (pointers, integers).
#pragma once

#include <atomic>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <new>
#include <optional>
#include <type_traits>

#include "settee/scheduler/detail/sync_point.hpp"

#if defined(__GNUC__)
#define SETTEE_DEQUE_INLINE [[gnu::always_inline]] inline
#define SETTEE_DEQUE_COLD [[gnu::noinline, gnu::cold]]
#else
#define SETTEE_DEQUE_INLINE inline
#define SETTEE_DEQUE_COLD
#endif

namespace settee::scheduler {

/// The paper's fences: a seq_cst fence in the owner's pop() and one in the thieves' steal().
/// A deque may instead take a policy object with the same two members that moves the whole
/// cost to the thief (an asymmetric fence: the owner's side only stops the compiler, the
/// thief's side makes every running thread of the process execute a full barrier).
struct SymmetricFences {
    static void owner_fence() noexcept { std::atomic_thread_fence(std::memory_order_seq_cst); }
    static void thief_fence() noexcept { std::atomic_thread_fence(std::memory_order_seq_cst); }
};

/// Result of one steal attempt.
template <class T>
struct Steal {
    enum class Status {
        success,    ///< `value` holds the stolen element
        empty,      ///< the deque looked empty
        lost_race,  ///< another thief or the owner took the element first; retrying may succeed
    };
    Status status;
    T value{};
};

/// A work-stealing deque. Make it, hand out one Owner and any number of Stealers; the deque
/// must outlive every handle.
///
///   ChaseLevDeque<Job*> dq;
///   auto owner = dq.owner();            // one thread at a time
///   auto thief = dq.stealer();          // any thread, copyable
///   owner.push(&job);
///   if (auto j = owner.pop()) run(**j);
///   auto s = thief.steal();              // s.status == Steal<Job*>::Status::success -> s.value
template <class T, class Fences = SymmetricFences>
class ChaseLevDeque {
    static_assert(std::is_trivially_copyable_v<T>, "elements are copied through atomics");
    static_assert(std::atomic<T>::is_always_lock_free, "elements must be lock-free atomics");
    struct Buffer;

public:
    explicit ChaseLevDeque(std::size_t initial_capacity = 256, Fences fences = {}) : fences_(fences) {
        std::size_t cap = 2;
        while (cap < initial_capacity) cap *= 2;
        buffer_.store(Buffer::make(cap), std::memory_order_relaxed);
        push_limit_.store(static_cast<std::int64_t>(cap), std::memory_order_relaxed);
    }
    ChaseLevDeque(const ChaseLevDeque&) = delete;
    ChaseLevDeque& operator=(const ChaseLevDeque&) = delete;
    ~ChaseLevDeque() {
        free_list(retired_);
        Buffer::destroy(buffer_.load(std::memory_order_relaxed));
    }

    /// Oldest elements the owner set aside for one other thread (Owner::reserve_oldest). Pass it
    /// to that thread with a happens-before edge (release/acquire, a mutex); it must call take()
    /// exactly once (for an empty one, never), and the deque must outlive it.
    class Reservation {
    public:
        Reservation() = default;
        [[nodiscard]] std::size_t size() const noexcept { return count_; }
        /// Copies the size() elements into out[0..size()), oldest first, and ends the
        /// reservation. Never blocks.
        void take(T* out) noexcept { d_->take_reserved(*this, out); }

    private:
        friend class ChaseLevDeque;
        ChaseLevDeque* d_ = nullptr;
        Buffer* buf_ = nullptr;  // the buffer the elements are in
        std::int64_t first_ = 0;
        std::size_t count_ = 0;
    };

    /// The owner's end. Exactly one thread uses it at a time (handing it to another thread needs
    /// a happens-before edge, e.g. a mutex or a release/acquire pair).
    class Owner {
    public:
        /// Pushes at the bottom; grows the buffer when full (allocates only then).
        SETTEE_DEQUE_INLINE void push(T value) noexcept { d_->push(value); }
        /// Pops the most recently pushed element, or nullopt when empty.
        SETTEE_DEQUE_INLINE std::optional<T> pop() noexcept {
            T v;
            if (d_->pop(v)) return v;
            return std::nullopt;
        }
        /// Same as pop() without std::optional: true, and `out` set, when an element was taken.
        SETTEE_DEQUE_INLINE bool pop(T& out) noexcept { return d_->pop(out); }
        /// Racy element count, exact when no thief is active.
        [[nodiscard]] std::size_t size_hint() const noexcept { return d_->size_hint(); }
        /// Sets aside the oldest min(max, n / 2) of the n elements present for one other thread
        /// and returns them as a Reservation; an empty one when n < 2 or the last reservation
        /// has not been taken yet. The elements are out of the deque for everybody else from
        /// here on (the newest stay, so the owner's next pop still finds one). Lock-free: one
        /// CAS on top per try, retried only when a thief took an element meanwhile.
        ///
        ///   auto r = owner.reserve_oldest(64);   // hand r to a thief (release/acquire) ...
        ///   T batch[64]; r.take(batch);          // ... which copies r.size() elements out
        Reservation reserve_oldest(std::size_t max) noexcept { return d_->reserve_oldest(max); }
        [[nodiscard]] std::size_t capacity() const noexcept { return d_->capacity(); }
        /// Installs the hook a poke() calls: from the owner's next push, on the owner's thread,
        /// after that push completed. Set it before any thief can poke; nullptr: pokes are ignored.
        void on_poke(void (*hook)(void*), void* context) noexcept {
            d_->poke_hook_ = hook;
            d_->poke_context_ = context;
        }
        /// Buffers grown out of but not yet freed (waiting for a moment without thieves).
        [[nodiscard]] std::size_t retired_buffers() const noexcept { return d_->retired_count(); }

    private:
        friend class ChaseLevDeque;
        explicit Owner(ChaseLevDeque* d) : d_(d) {}
        ChaseLevDeque* d_;
    };

    /// A thief's end. Copyable; any thread.
    class Stealer {
    public:
        Stealer() = default;
        /// Tries to take the oldest element. Never blocks; lock-free.
        Steal<T> steal() noexcept { return d_->steal(); }
        /// Racy: true when the deque looked empty.
        [[nodiscard]] bool empty_hint() const noexcept { return d_->size_hint() == 0; }
        /// Makes the owner's next push() call the on_poke() hook (design note). Never blocks.
        void poke() noexcept {
            // release: pairs with the acquire exchange in push_full(), so what the caller wrote
            // before the poke (the pool's request word) is visible to the hook.
            SETTEE_SYNC_POINT();
            d_->push_limit_.store(kPoked, std::memory_order_release);
        }
        /// Racy element count (two relaxed loads).
        [[nodiscard]] std::size_t size_hint() const noexcept { return d_->size_hint(); }

    private:
        friend class ChaseLevDeque;
        explicit Stealer(ChaseLevDeque* d) : d_(d) {}
        ChaseLevDeque* d_ = nullptr;
    };

    /// The owner handle; call once.
    Owner owner() noexcept {
        assert(!owner_taken_ && "ChaseLevDeque has exactly one owner");
        owner_taken_ = true;
        return Owner(this);
    }
    Stealer stealer() noexcept { return Stealer(this); }

private:
    struct Buffer {
        std::size_t mask;
        Buffer* retired_next;  // owner-private list of buffers waiting to be freed
        std::atomic<T>* slots() noexcept { return reinterpret_cast<std::atomic<T>*>(this + 1); }

        static Buffer* make(std::size_t cap) {
            void* raw = ::operator new(sizeof(Buffer) + cap * sizeof(std::atomic<T>));
            auto* b = ::new (raw) Buffer{cap - 1, nullptr};
            for (std::size_t i = 0; i < cap; ++i) ::new (b->slots() + i) std::atomic<T>();
            return b;
        }
        static void destroy(Buffer* b) noexcept { ::operator delete(b); }
        T load(std::int64_t i) noexcept {
            return slots()[static_cast<std::size_t>(i) & mask].load(std::memory_order_relaxed);
        }
        void store(std::int64_t i, T v) noexcept {
            slots()[static_cast<std::size_t>(i) & mask].store(v, std::memory_order_relaxed);
        }
    };

    SETTEE_DEQUE_INLINE void push(T value) noexcept {
        SETTEE_SYNC_POINT();
        const std::int64_t b = bottom_.load(std::memory_order_relaxed);
        Buffer* buf = buffer_.load(std::memory_order_relaxed);  // owner is the only writer
        // relaxed: our own store or a thief's poke; push_full() re-reads it with an exchange.
        if (b >= push_limit_.load(std::memory_order_relaxed)) [[unlikely]] {
            push_full(value);
            return;
        }
        SETTEE_SYNC_POINT();
        buf->store(b, value);
        // release: the slot write above (and the job it points to) becomes visible to a thief
        // whose acquire load of bottom_ in steal() reads this value. The paper's release fence
        // + relaxed store is equivalent; a release store is the same instruction on x86 and is
        // understood by ThreadSanitizer, which does not model fences.
        SETTEE_SYNC_POINT();
        bottom_.store(b + 1, std::memory_order_release);
    }

    // The buffer looked full by our cached top_: refresh it, grow if it really is full.
    SETTEE_DEQUE_COLD void push_full(T value) noexcept {
        const std::int64_t b = bottom_.load(std::memory_order_relaxed);
        Buffer* buf = buffer_.load(std::memory_order_relaxed);
        // acquire: pairs with the thieves' CAS on top_, so slots they consumed may be reused.
        SETTEE_SYNC_POINT();
        top_cache_ = top_.load(std::memory_order_acquire);
        // acquire: pairs with the release store in take_reserved(), so reserved slots are
        // reused only after the taker read them; while a reservation is open, its slots count
        // as occupied (design note).
        SETTEE_SYNC_POINT();
        const std::int64_t r = reserved_.load(std::memory_order_acquire);
        if (r != kNone && r < top_cache_) top_cache_ = r;
        if (b - top_cache_ > static_cast<std::int64_t>(buf->mask)) buf = grow(buf, top_cache_, b);
        SETTEE_SYNC_POINT();
        buf->store(b, value);
        // release: as in push().
        SETTEE_SYNC_POINT();
        bottom_.store(b + 1, std::memory_order_release);
        // acquire: pairs with the release store in poke(). The exchange returns a poke stored
        // since our last refresh exactly once (design note).
        SETTEE_SYNC_POINT();
        const std::int64_t old =
            push_limit_.exchange(top_cache_ + static_cast<std::int64_t>(buf->mask) + 1, std::memory_order_acquire);
        if (old == kPoked && poke_hook_ != nullptr) poke_hook_(poke_context_);
    }

    SETTEE_DEQUE_INLINE bool pop(T& out) noexcept {
        SETTEE_SYNC_POINT();
        const std::int64_t b = bottom_.load(std::memory_order_relaxed) - 1;
        Buffer* buf = buffer_.load(std::memory_order_relaxed);
        SETTEE_SYNC_POINT();
        bottom_.store(b, std::memory_order_relaxed);
        // seq_cst fence (or the owner half of an asymmetric one): orders the bottom_ store
        // before the top_ load against the thief's fence between its top_ and bottom_ loads
        // (the store-load pair of the algorithm).
        SETTEE_SYNC_POINT();
        fences_.owner_fence();
        SETTEE_SYNC_POINT();
        std::int64_t t = top_.load(std::memory_order_relaxed);
        bool got = false;
        if (t < b) [[likely]] {
            SETTEE_SYNC_POINT();
            out = buf->load(b);
            got = true;
        } else if (t == b) {
            // Last element: race the thieves for it.
            SETTEE_SYNC_POINT();
            out = buf->load(b);
            SETTEE_SYNC_POINT();
            got = top_.compare_exchange_strong(t, t + 1, std::memory_order_seq_cst,
                                               std::memory_order_relaxed);
            SETTEE_SYNC_POINT();
            bottom_.store(b + 1, std::memory_order_relaxed);
        } else {
            SETTEE_SYNC_POINT();
            bottom_.store(b + 1, std::memory_order_relaxed);  // was empty
        }
        if (retired_ != nullptr) [[unlikely]]
            try_reclaim();
        return got;
    }

    Steal<T> steal() noexcept {
        // Cheap emptiness check first so idle workers scanning victims write nothing shared.
        // relaxed: a hint; the real check follows.
        SETTEE_SYNC_POINT();
        if (top_.load(std::memory_order_relaxed) >= bottom_.load(std::memory_order_relaxed))
            return {Steal<T>::Status::empty};
        // seq_cst: the announcement precedes our buffer_ load in S (see reclamation note).
        SETTEE_SYNC_POINT();
        thieves_.fetch_add(1, std::memory_order_seq_cst);
        // acquire: pairs with the thieves' CAS on top_ (and owner's), for the slot contents.
        SETTEE_SYNC_POINT();
        std::int64_t t = top_.load(std::memory_order_acquire);
        // seq_cst fence (or the heavy half of an asymmetric one): pairs with the fence in
        // pop(); see the one-element race.
        SETTEE_SYNC_POINT();
        fences_.thief_fence();
        // acquire: pairs with the release store in push(), so slot b-1 is written.
        SETTEE_SYNC_POINT();
        const std::int64_t b = bottom_.load(std::memory_order_acquire);
        Steal<T> result{Steal<T>::Status::empty};
        if (t < b) {
            // seq_cst load: after our announcement in S, so a buffer we see is not freed
            // before we retract (reclamation note). It is also the consume/acquire of the
            // buffer contents copied by grow().
            SETTEE_SYNC_POINT();
            Buffer* buf = buffer_.load(std::memory_order_seq_cst);
            SETTEE_SYNC_POINT();
            T value = buf->load(t);
            SETTEE_SYNC_POINT();
            if (top_.compare_exchange_strong(t, t + 1, std::memory_order_seq_cst,
                                             std::memory_order_relaxed))
                result = {Steal<T>::Status::success, value};
            else
                result = {Steal<T>::Status::lost_race};
        }
        // release: our buffer reads happen-before a free by the owner whose seq_cst load of
        // thieves_ reads the value this decrement wrote (or a later one).
        SETTEE_SYNC_POINT();
        thieves_.fetch_sub(1, std::memory_order_release);
        return result;
    }

    // The owner's batch claim; the argument is in the design note ("Batches leave through the
    // owner").
    SETTEE_DEQUE_COLD Reservation reserve_oldest(std::size_t max) noexcept {
        // acquire: pairs with the release store in take_reserved() (the previous reservation's
        // slots were read before a later push may reuse them).
        SETTEE_SYNC_POINT();
        if (reserved_.load(std::memory_order_acquire) != kNone) return {};
        const std::int64_t b = bottom_.load(std::memory_order_relaxed);  // owner is the only writer
        Buffer* buf = buffer_.load(std::memory_order_relaxed);
        // relaxed: only a first guess for the CAS, which reads top_ again atomically.
        SETTEE_SYNC_POINT();
        std::int64_t t = top_.load(std::memory_order_relaxed);
        for (;;) {
            const std::int64_t n = b - t;
            if (n < 2 || max == 0) return {};
            const std::int64_t k =
                static_cast<std::int64_t>(max) < n / 2 ? static_cast<std::int64_t>(max) : n / 2;
            // seq_cst like every CAS on top_. Failure: relaxed, t is re-read and k recomputed.
            SETTEE_SYNC_POINT();
            if (top_.compare_exchange_strong(t, t + k, std::memory_order_seq_cst, std::memory_order_relaxed)) {
                // relaxed: read back only by this thread (push_full, try_reclaim, above); the
                // taker's store of kNone comes later in its modification order, since the taker
                // receives the reservation through a happens-before edge from here.
                reserved_.store(t, std::memory_order_relaxed);
                Reservation r;
                r.d_ = this;
                r.buf_ = buf;
                r.first_ = t;
                r.count_ = static_cast<std::size_t>(k);
                return r;
            }
        }
    }

    void take_reserved(const Reservation& r, T* out) noexcept {
        for (std::size_t i = 0; i < r.count_; ++i) {
            SETTEE_SYNC_POINT();
            out[i] = r.buf_->load(r.first_ + static_cast<std::int64_t>(i));
        }
        // release: our slot reads happen-before the owner reuses the slots (acquire load in
        // push_full()) or frees a buffer they are in (acquire load in try_reclaim()).
        SETTEE_SYNC_POINT();
        reserved_.store(kNone, std::memory_order_release);
    }

    SETTEE_DEQUE_COLD Buffer* grow(Buffer* old, std::int64_t t, std::int64_t b) noexcept {
        Buffer* bigger = Buffer::make((old->mask + 1) * 2);
        for (std::int64_t i = t; i < b; ++i) {
            SETTEE_SYNC_POINT();
            bigger->store(i, old->load(i));
        }
        // seq_cst: publishes the copied slots (release) and is the owner's half of the
        // reclamation argument (before the thieves_ read in try_reclaim()).
        SETTEE_SYNC_POINT();
        buffer_.store(bigger, std::memory_order_seq_cst);
        old->retired_next = retired_;
        retired_ = old;
        try_reclaim();
        return bigger;
    }

    SETTEE_DEQUE_COLD void try_reclaim() noexcept {
        // seq_cst: after the buffer_ store in S; acquire half pairs with the thieves' release
        // decrement.
        SETTEE_SYNC_POINT();
        if (thieves_.load(std::memory_order_seq_cst) != 0) return;
        // acquire: pairs with the release store in take_reserved(); an open reservation may
        // name a retired buffer.
        SETTEE_SYNC_POINT();
        if (reserved_.load(std::memory_order_acquire) != kNone) return;
        SETTEE_SYNC_POINT();
        free_list(retired_);
        retired_ = nullptr;
    }

    static void free_list(Buffer* b) noexcept {
        while (b != nullptr) {
            Buffer* next = b->retired_next;
            Buffer::destroy(b);
            b = next;
        }
    }

    std::size_t size_hint() const noexcept {
        const std::int64_t n =
            bottom_.load(std::memory_order_relaxed) - top_.load(std::memory_order_relaxed);
        return n > 0 ? static_cast<std::size_t>(n) : 0;
    }
    std::size_t capacity() const noexcept {
        return buffer_.load(std::memory_order_relaxed)->mask + 1;
    }
    std::size_t retired_count() const noexcept {
        std::size_t n = 0;
        for (Buffer* b = retired_; b != nullptr; b = b->retired_next) ++n;
        return n;
    }

    static constexpr std::size_t kLine = 64;

    static constexpr std::int64_t kNone = -1;
    static constexpr std::int64_t kPoked = INT64_MIN;

    // Written by thieves (and by the owner's last-element CAS).
    alignas(kLine) std::atomic<std::int64_t> top_{0};
    std::atomic<std::uint32_t> thieves_{0};
    // Start of the open reservation or kNone: set by the owner, cleared by the taker.
    std::atomic<std::int64_t> reserved_{kNone};
    // Written by the owner only.
    alignas(kLine) std::atomic<std::int64_t> bottom_{0};
    std::atomic<Buffer*> buffer_{nullptr};
    std::int64_t top_cache_ = 0;  // owner's last view of top_ (top_ only grows)
    // top_cache_ + capacity, or kPoked: the push fast path's bound (poke()).
    std::atomic<std::int64_t> push_limit_{0};
    void (*poke_hook_)(void*) = nullptr;
    void* poke_context_ = nullptr;
    Buffer* retired_ = nullptr;
    bool owner_taken_ = false;
    [[no_unique_address]] Fences fences_;
};

}  // namespace settee::scheduler

#undef SETTEE_DEQUE_INLINE
#undef SETTEE_DEQUE_COLD
