// The Python module kickverify.ocp._bridge.
//
// A Pinocchio model crosses from Python as its own text serialisation (Model.saveToString()),
// is loaded here as pinocchio::Model and cast to casadi::SX. Every builder returns the
// casadi::Function serialised to a string (ASCII); Python reads it back with
// casadi.Function.deserialize, so this module never links CasADi's SWIG module.
#include "bridge.hpp"

#include <pinocchio/serialization.hpp>

#include <boost/version.hpp>
#include <casadi/config.h>

#include <pybind11/pybind11.h>

#include <memory>
#include <string>

namespace py = pybind11;

namespace kickverify_bridge
{
  namespace
  {
    // Same return type as pybind11 expects for a Python str made of ASCII characters.
    py::str serialized(const ::casadi::Function & f)
    {
      return py::str(f.serialize());
    }

    class Model
    {
    public:
      explicit Model(const std::string & text)
      {
        pinocchio::Model model;
        try
        {
          model.loadFromString(text);
        }
        catch (const std::exception & e)
        {
          throw std::invalid_argument(
            std::string("cannot read the Pinocchio model text (Model.saveToString()): ") + e.what());
        }
        nq_ = model.nq;
        nv_ = model.nv;
        name_ = model.name;
        ad_model_ = std::make_unique<ADModel>(model.cast<SX>());
      }

      int nq() const
      {
        return nq_;
      }
      int nv() const
      {
        return nv_;
      }
      const std::string & name() const
      {
        return name_;
      }
      const ADModel & ad() const
      {
        return *ad_model_;
      }

    private:
      int nq_ = 0;
      int nv_ = 0;
      std::string name_;
      std::unique_ptr<ADModel> ad_model_;
    };
  } // namespace
} // namespace kickverify_bridge

PYBIND11_MODULE(_bridge, m)
{
  using namespace kickverify_bridge;
  m.doc() = "Pinocchio algorithms with casadi::SX scalars; builders return serialised "
            "casadi.Function strings (see kickverify.ocp.bridge).";

  // Versions of the headers this module was compiled against; the loader compares them with
  // pinocchio.__version__ and casadi.__version__ at import.
  m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  m.attr("CASADI_VERSION") = CASADI_VERSION_STRING;
  m.attr("BOOST_VERSION") = BOOST_LIB_VERSION;
  m.attr("EIGEN_VERSION") = std::to_string(EIGEN_WORLD_VERSION) + "."
                            + std::to_string(EIGEN_MAJOR_VERSION) + "."
                            + std::to_string(EIGEN_MINOR_VERSION);
#ifdef KICKVERIFY_BRIDGE_BUILD_INFO
  m.attr("BUILD_INFO") = KICKVERIFY_BRIDGE_BUILD_INFO;
#else
  m.attr("BUILD_INFO") = "";
#endif

  py::class_<Model>(m, "Model", "A Pinocchio model cast to casadi::SX.")
    .def(py::init<const std::string &>(), py::arg("text"),
         "Load the model from the text of pinocchio.Model.saveToString().")
    .def_property_readonly("nq", &Model::nq)
    .def_property_readonly("nv", &Model::nv)
    .def_property_readonly("name", &Model::name)
    .def("aba", [](const Model & self) { return serialized(make_aba(self.ad())); })
    .def("rnea", [](const Model & self) { return serialized(make_rnea(self.ad())); })
    .def("crba", [](const Model & self) { return serialized(make_crba(self.ad())); })
    .def("bias", [](const Model & self) { return serialized(make_bias(self.ad())); })
    .def("gravity", [](const Model & self) { return serialized(make_gravity(self.ad())); })
    .def(
      "frame_placement",
      [](const Model & self, long frame_id) {
        return serialized(make_frame_placement(self.ad(), frame_id));
      },
      py::arg("frame_id"))
    .def(
      "frame_velocity",
      [](const Model & self, long frame_id, int reference) {
        return serialized(make_frame_velocity(self.ad(), frame_id, reference));
      },
      py::arg("frame_id"), py::arg("reference"))
    .def(
      "frame_acceleration",
      [](const Model & self, long frame_id, int reference, bool classical) {
        return serialized(make_frame_acceleration(self.ad(), frame_id, reference, classical));
      },
      py::arg("frame_id"), py::arg("reference"), py::arg("classical") = false)
    .def(
      "frame_jacobian",
      [](const Model & self, long frame_id, int reference) {
        return serialized(make_frame_jacobian(self.ad(), frame_id, reference));
      },
      py::arg("frame_id"), py::arg("reference"))
    .def("com", [](const Model & self) { return serialized(make_com(self.ad())); })
    .def("com_jacobian", [](const Model & self) { return serialized(make_com_jacobian(self.ad())); })
    .def(
      "centroidal_momentum",
      [](const Model & self) { return serialized(make_centroidal_momentum(self.ad())); })
    .def(
      "centroidal_map", [](const Model & self) { return serialized(make_centroidal_map(self.ad())); });
}
