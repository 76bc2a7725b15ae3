// VtkRecorder (vtk_recorder.hpp).
#include "settee/sim/simulation/vtk_recorder.hpp"

#include <algorithm>
#include <stdexcept>
#include <system_error>

#include "settee/sim/collision/collision_model.hpp"
#include "settee/sim/collision/contact_mapping.hpp"
#include "settee/sim/core/node.hpp"
#include "settee/sim/forcefield/spring_force_field.hpp"
#include "settee/sim/mechanics/mechanical_state.hpp"
#include "settee/sim/topology/topology.hpp"
#include "settee/sim/visual/visual_model.hpp"

namespace settee::sim {

namespace {

void append_xyz(std::vector<double>& out, const Vec3& p) { out.insert(out.end(), {p.x(), p.y(), p.z()}); }

/// The positions of a state of either template as x y z per point (a frame's centre), and its
/// velocities (a frame's linear one) as the point array "velocity".
VtkRecorder::Gather positions_of(const BaseMechanicalState& s) {
    if (const auto* v = dynamic_cast<const MechanicalObject<Vec3Types>*>(&s))
        return [v](std::vector<double>& out, std::vector<io::VtkPointArray>& data) {
            out.clear();
            for (const Vec3& p : *v->position) append_xyz(out, p);
            data.resize(1);
            data[0].name = "velocity";
            data[0].values.clear();
            for (const Vec3& d : *v->velocity) append_xyz(data[0].values, d);
        };
    if (const auto* r = dynamic_cast<const MechanicalObject<Rigid3Types>*>(&s))
        return [r](std::vector<double>& out, std::vector<io::VtkPointArray>& data) {
            out.clear();
            for (const RigidCoord& c : *r->position) append_xyz(out, c.center);
            data.resize(1);
            data[0].name = "velocity";
            data[0].values.clear();
            for (const RigidDeriv& d : *r->velocity) append_xyz(data[0].values, d.linear);
        };
    throw s.error("no VTK output for a state of template " + std::string(s.template_name()));
}

void add_surface(const Topology& t, io::VtkCells& c) {
    c.triangles.assign(t.triangles().begin(), t.triangles().end());
    c.quads.assign(t.quads().begin(), t.quads().end());
}

void add_edges(const Topology& t, io::VtkCells& c) { c.lines.insert(c.lines.end(), t.edges().begin(), t.edges().end()); }

void all_vertices(std::size_t n, io::VtkCells& c) {
    c.vertices.resize(n);
    for (std::size_t i = 0; i < n; ++i) c.vertices[i] = static_cast<std::uint32_t>(i);
}

io::VtkCells state_cells(const BaseMechanicalState& s, bool& volume) {
    io::VtkCells c;
    const Node& node = *s.node();
    const Topology* t = node.find<Topology>();
    volume = t && (!t->tetrahedra().empty() || !t->hexahedra().empty());
    if (volume) {
        c.tetrahedra.assign(t->tetrahedra().begin(), t->tetrahedra().end());
        c.hexahedra.assign(t->hexahedra().begin(), t->hexahedra().end());
        return c;
    }
    if (t) {
        add_surface(*t, c);
        add_edges(*t, c);
    }
    for (const Object* o : node.objects())
        if (const auto* springs = dynamic_cast<const SpringForceField*>(o))
            if (&springs->state1() == &s && &springs->state2() == &s)
                for (const Spring& sp : springs->springs()) c.lines.push_back({sp.a, sp.b});
    if (c.count() == 0) all_vertices(s.size(), c);
    return c;
}

io::VtkCells visual_cells(const VisualModel& v) {
    io::VtkCells c;
    const std::vector<unsigned>& tri = *v.triangles;
    for (std::size_t i = 0; i + 2 < tri.size(); i += 3) c.triangles.push_back({tri[i], tri[i + 1], tri[i + 2]});
    if (c.count() == 0) all_vertices(v.position->size(), c);
    return c;
}

io::VtkCells collision_cells(const CollisionModel& m, const BaseMechanicalState& s) {
    io::VtkCells c;
    if (const Topology* t = m.node()->find<Topology>()) {
        if (m.kind() == CollisionModel::Kind::triangle) add_surface(*t, c);
        if (m.kind() == CollisionModel::Kind::line) add_edges(*t, c);
    }
    if (c.count() == 0) all_vertices(s.size(), c);
    return c;
}

/// `node path _ object name` with '/' and anything unsafe in a file name as '_'.
std::string base_name(const Object& o) {
    std::string path = o.node() ? o.node()->path() : "/";
    std::string name = path == "/" ? o.name() : path.substr(1) + "/" + o.name();
    for (char& ch : name) {
        const bool safe = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
                          ch == '-' || ch == '.';
        if (!safe) ch = '_';
    }
    return name.empty() ? std::string("object") : name;
}

void create_folder(const std::filesystem::path& folder) {
    std::error_code ec;
    std::filesystem::create_directories(folder, ec);
    if (ec || !std::filesystem::is_directory(folder))
        throw std::runtime_error("cannot create folder " + folder.string() + ": " +
                                 (ec ? ec.message() : std::string("it exists and is not a folder")));
}

}  // namespace

VtkRecorder::VtkRecorder(const Scene& scene, const std::filesystem::path& folder) : folder_(folder) {
    create_folder(folder_);
    std::vector<std::string> taken;
    for (const Object* o : scene.objects_in_order()) {
        Series s;
        s.source = o;
        std::size_t size = 0;
        if (const auto* state = dynamic_cast<const BaseMechanicalState*>(o)) {
            if (is_contact_state(*state)) continue;  // they come and go with the contacts
            s.cells = state_cells(*state, s.volume);
            points_.push_back(positions_of(*state));
            size = state->size();
        } else if (const auto* visual = dynamic_cast<const VisualModel*>(o)) {
            s.cells = visual_cells(*visual);
            points_.push_back([visual](std::vector<double>& out, std::vector<io::VtkPointArray>& data) {
                out.clear();
                for (const Vec3& p : *visual->position) append_xyz(out, p);
                data.clear();
            });
            size = visual->position->size();
        } else if (const auto* collision = dynamic_cast<const CollisionModel*>(o)) {
            const BaseMechanicalState* over = collision->node()->find<BaseMechanicalState>();
            if (!over) throw collision->error("a collision model needs a mechanical state in its node");
            s.cells = collision_cells(*collision, *over);
            points_.push_back(positions_of(*over));
            size = over->size();
        } else {
            continue;
        }
        if (s.cells.max_index() >= static_cast<std::int64_t>(size))
            throw o->error("no VTK output: its cells use point " + std::to_string(s.cells.max_index()) +
                           " but it has " + std::to_string(size) + " points");
        const std::string base = base_name(*o);
        s.name = base;
        for (int k = 2; std::find(taken.begin(), taken.end(), s.name) != taken.end(); ++k)
            s.name = base + "_" + std::to_string(k);
        taken.push_back(s.name);
        create_folder(folder_ / s.name);
        series_.push_back(std::move(s));
    }
}

std::filesystem::path VtkRecorder::collection(std::size_t k) const { return folder_ / (series_.at(k).name + ".pvd"); }

void VtkRecorder::record(double t) {
    std::string frame = std::to_string(frames_);
    if (frame.size() < 6) frame.insert(0, 6 - frame.size(), '0');
    for (std::size_t k = 0; k < series_.size(); ++k) {
        Series& s = series_[k];
        points_[k](scratch_, scratch_data_);
        const std::string file = s.name + "/" + s.name + "_" + frame + (s.volume ? ".vtu" : ".vtp");
        if (s.volume)
            io::write_vtu(folder_ / file, scratch_, s.cells, scratch_data_);
        else
            io::write_vtp(folder_ / file, scratch_, s.cells, scratch_data_);
        s.frames.push_back({t, file});
    }
    ++frames_;
    if (frames_ <= 64 || frames_ % 64 == 0) finish();
}

void VtkRecorder::finish() {
    if (listed_ == frames_) return;
    for (std::size_t k = 0; k < series_.size(); ++k) io::write_pvd(collection(k), series_[k].frames);
    listed_ = frames_;
}

VtkRecorder::~VtkRecorder() {
    try {
        finish();
    } catch (const std::exception&) {
        // A destructor cannot report it; finish() called by the owner does.
    }
}

}  // namespace settee::sim
