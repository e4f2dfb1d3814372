from django.urls import path

from calibration import views

app_name = "calibration"

urlpatterns = [
    path("customers/", views.customer_list, name="customers"),
    path("customers/new/", views.customer_form, name="customer-new"),
    path("customers/<int:pk>/", views.customer_detail, name="customer"),
    path("customers/<int:pk>/edit/", views.customer_form, name="customer-edit"),
    path("cameras/", views.camera_list, name="cameras"),
    path("cameras/new/", views.camera_form, name="camera-new"),
    path("cameras/<int:pk>/", views.camera_detail, name="camera"),
    path("cameras/<int:pk>/edit/", views.camera_form, name="camera-edit"),
    path("calibrators/", views.calibrator_list, name="calibrators"),
    path("calibrators/new/", views.calibrator_form, name="calibrator-new"),
    path("calibrators/<int:pk>/", views.calibrator_detail, name="calibrator"),
    path("calibrators/<int:pk>/edit/", views.calibrator_form, name="calibrator-edit"),
    path("calibrators/<int:pk>/configurations/", views.calibrator_configuration_create, name="configuration-new"),
    path("calibrators/<int:pk>/configurations/<int:configuration_pk>/certificate/",
         views.configuration_certificate_file, name="configuration-certificate"),
    path("equipment/", views.equipment_list, name="equipment"),
    path("equipment/new/", views.equipment_form, name="equipment-new"),
    path("equipment/<int:pk>/", views.equipment_detail, name="equipment-item"),
    path("equipment/<int:pk>/edit/", views.equipment_form, name="equipment-edit"),
    path("equipment/<int:pk>/certificates/", views.equipment_certificate_create, name="equipment-certificate-new"),
    path("equipment/<int:pk>/certificates/<int:certificate_pk>/", views.equipment_certificate_file,
         name="equipment-certificate-file"),
    path("calibrations/", views.calibration_list, name="calibrations"),
    path("calibrations/new/", views.calibration_form, name="calibration-new"),
    path("calibrations/<int:pk>/", views.calibration_detail, name="calibration"),
    path("calibrations/<int:pk>/edit/", views.calibration_form, name="calibration-edit"),
    path("calibrations/<int:pk>/plates/", views.plate_create, name="plate-new"),
    path("calibrations/<int:pk>/specification/", views.specification_form, name="specification"),
    path("plates/<int:pk>/", views.plate_detail, name="plate"),
    path("plates/<int:pk>/rtables/", views.plate_upload, name="plate-upload"),
    path("staff/", views.staff_accounts, name="staff"),
    path("staff/<int:pk>/", views.staff_account_update, name="staff-edit"),
    path("staff/authorisations/", views.staff_authorisation_grant, name="authorisation-new"),
    path("staff/authorisations/<int:pk>/revoke/", views.staff_authorisation_revoke, name="authorisation-revoke"),
    path("plates/<int:pk>/files/<str:kind>/<int:file_pk>/", views.received_file, name="received-file"),
    path("plates/<int:pk>/reduce/", views.plate_reduce, name="plate-reduce"),
]
