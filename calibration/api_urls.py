from django.urls import path

from calibration import api

urlpatterns = [
    path("token/", api.TokenView.as_view(), name="api-token"),
    path("customers/", api.CustomerList.as_view(), name="api-customers"),
    path("customers/<int:pk>/", api.CustomerDetail.as_view(), name="api-customer"),
    path("cameras/", api.CameraList.as_view(), name="api-cameras"),
    path("cameras/<int:pk>/", api.CameraDetail.as_view(), name="api-camera"),
    path("calibrators/", api.CalibratorList.as_view(), name="api-calibrators"),
    path("calibrators/<int:pk>/", api.CalibratorDetail.as_view(), name="api-calibrator"),
    path("calibrators/<int:pk>/configurations/", api.CalibratorConfigurations.as_view(),
         name="api-calibrator-configurations"),
    path("calibrations/", api.CalibrationList.as_view(), name="api-calibrations"),
    path("calibrations/<int:pk>/", api.CalibrationDetail.as_view(), name="api-calibration"),
    path("calibrations/<int:pk>/plates/", api.PlateList.as_view(), name="api-plates"),
    path("calibrations/<int:pk>/certified/", api.CalibrationCertified.as_view(), name="api-calibration-certified"),
    path("plates/<int:pk>/", api.PlateDetail.as_view(), name="api-plate"),
    path("plates/<int:pk>/rtables/", api.PlateRTables.as_view(), name="api-plate-rtables"),
    path("plates/<int:pk>/reduction/", api.PlateReduction.as_view(), name="api-plate-reduction"),
]
